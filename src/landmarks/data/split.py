"""Train/evaluation splits: mask generation and training never see an evaluation query image.

A split turns a dataset into folds. Each fold names the images that mask generation and training may use and the
evaluation pairs scored with the detector trained on that fold; every evaluation pair belongs to exactly one fold,
so all combinations are scored on the same pairs.

- :class:`TemporalCut` (the study's rule, for long-term deployments such as the synthetic world): the last
  traversals are held out; their images are the evaluation queries and never used for training.
- :class:`PlaceFolds` (for small real sets where every visit is also a query): places are split into contiguous
  blocks; a fold trains on the other blocks' images and evaluates the pairs of its own block. Contiguous blocks
  keep near-duplicate neighbouring places (consecutive metres of one path) on the same side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from landmarks.data.records import DataError, Dataset


@dataclass(frozen=True)
class Fold:
    index: int
    train_ids: tuple[str, ...]
    eval_pair_ids: tuple[int, ...]


class TemporalCut:
    """Hold out the last ``n_eval_traversals`` traversals: pairs whose query lies in them are evaluated, and only
    images of earlier traversals are used for training (the map traversal included: it is known at teach time)."""

    def __init__(self, n_eval_traversals: int = 3):
        if n_eval_traversals < 1:
            raise ValueError("n_eval_traversals must be at least 1")
        self.n_eval_traversals = n_eval_traversals

    def __call__(self, dataset: Dataset) -> list[Fold]:
        traversals = dataset.traversals
        if len(traversals) <= self.n_eval_traversals:
            names = dataset.meta.get("traversals") or traversals
            listed = ", ".join(map(str, names[:10])) + (", ..." if len(names) > 10 else "")
            raise DataError(f"{dataset.name}: {len(traversals)} traversal(s) ({listed}) cannot hold out "
                            f"dataset.split.n_eval_traversals={self.n_eval_traversals} for evaluation: it needs more "
                            "traversals than that")
        held_out = set(traversals[-self.n_eval_traversals:])
        train = tuple(r.image_id for r in dataset.records if r.traversal not in held_out)
        pairs = tuple(
            p.pair_id for p in dataset.pairs
            if dataset.record(p.query_id).traversal in held_out
            and dataset.record(p.map_id).traversal not in held_out
        )
        return [Fold(0, train, pairs)]


class PlaceFolds:
    """Split the places into ``n_folds`` contiguous blocks of (nearly) equal size."""

    def __init__(self, n_folds: int = 2):
        if n_folds < 2:
            raise ValueError("PlaceFolds needs at least 2 folds (use TemporalCut for a single split)")
        self.n_folds = n_folds

    def __call__(self, dataset: Dataset) -> list[Fold]:
        places = dataset.places
        if len(places) < self.n_folds:
            raise DataError(f"{dataset.name}: {len(places)} place(s) cannot make dataset.split.n_folds={self.n_folds} "
                            "folds: it needs at least as many places as folds")
        blocks = np.array_split(np.asarray(places), self.n_folds)
        folds = []
        for k, block in enumerate(blocks):
            block = set(block.tolist())
            train = tuple(r.image_id for r in dataset.records if r.place not in block)
            pairs = tuple(p.pair_id for p in dataset.pairs if dataset.record(p.query_id).place in block)
            folds.append(Fold(k, train, pairs))
        return folds


def check_folds(dataset: Dataset, folds: list[Fold]) -> None:
    """Raise if a fold trains on one of its own evaluation query images or a pair is in two folds."""
    seen: set[int] = set()
    by_id = {p.pair_id: p for p in dataset.pairs}
    for fold in folds:
        train = set(fold.train_ids)
        for pid in fold.eval_pair_ids:
            if pid in seen:
                raise DataError(f"{dataset.name}: pair {pid} is in two folds")
            seen.add(pid)
            if by_id[pid].query_id in train:
                raise DataError(f"{dataset.name}: fold {fold.index} trains on evaluation query {by_id[pid].query_id}")


def spread_subset(records, max_images: int | None, key: str = "dataset.max_train_images") -> list[str]:
    """At most ``max_images`` image ids of ``records``, spread evenly over places and traversals (deterministic).

    Records are ordered by (traversal, place) and every k-th is taken, so each place and each traversal keeps a
    share. ``None`` (or a limit at least the number of records) keeps them all. Any other value than an integer >= 1
    is refused in one line naming ``key``, the config key it comes from.
    """
    if max_images is not None and (isinstance(max_images, bool) or not isinstance(max_images, int) or max_images < 1):
        raise DataError(f"{key}={max_images!r}: expected an integer >= 1, or null for all images")
    ordered = sorted(records, key=lambda r: (r.traversal, r.place))
    if max_images is None or max_images >= len(ordered):
        return [r.image_id for r in ordered]
    picks = np.linspace(0, len(ordered) - 1, max_images).round().astype(int)
    return [ordered[i].image_id for i in picks]
