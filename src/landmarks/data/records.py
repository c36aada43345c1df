"""The data contract shared by every stage: image records, evaluation pairs and a dataset that holds both.

Sign convention for every horizontal shift in this project: ``gt = x(query) - x(map)``. A scene point at
column ``u`` of the map image appears near column ``u + gt`` of the query image.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np


class DataError(ValueError):
    """Bad input data. The message is one line that names the offending file (or item) and the problem."""


@dataclass(frozen=True)
class ImageRecord:
    """One image of a teach-and-repeat dataset.

    image_id: unique, filesystem-safe identifier (also the rectified file's stem).
    place: index of the place along the route (0-based, in path order).
    traversal: index of the traversal (visit), 0-based, in time order.
    time: UNIX seconds of the capture (or a time assigned by a documented rule when a source has only an order).
    condition: the image's condition label (day / twilight / night, a season; ``landmarks.data.conditions``) where
    the rectified artifact records one, else None. Loaders leave it None: rectify labels the images.
    """

    image_id: str
    place: int
    traversal: int
    time: float
    condition: str | None = None


@dataclass(frozen=True)
class Pair:
    """An evaluation pair: the map (teach) image, the query (repeat) image, and ``gt_px = x(query) - x(map)``
    in pixels at the width of the images the pair refers to; NaN when no ground truth was given (a pair to align,
    not to score)."""

    pair_id: int
    map_id: str
    query_id: str
    gt_px: float


@dataclass
class Dataset:
    """Images of places x traversals, the evaluation pairs, and a function that reads an image by id.

    ``width``/``height`` are the size of the images ``read_image`` returns; ``gt_px`` of every pair is in pixels
    at that width. ``read_labels`` (optional) returns an int32 label image for datasets with ground-truth
    object masks (the synthetic world); see ``landmarks.data.synthetic`` for its label encoding.
    Either every pair has a finite ground truth or none has (all NaN: :attr:`has_ground_truth` is False).
    """

    name: str
    records: tuple[ImageRecord, ...]
    pairs: tuple[Pair, ...]
    width: int
    height: int
    read_image: Callable[[str], np.ndarray]
    read_labels: Callable[[str], np.ndarray] | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        ids = [r.image_id for r in self.records]
        if len(set(ids)) != len(ids):
            dup = next(i for i in ids if ids.count(i) > 1)
            raise DataError(f"{self.name}: duplicate image id {dup!r}")
        known = set(ids)
        unknown = [p for p in self.pairs if np.isnan(p.gt_px)]
        for p in self.pairs:
            for side in (p.map_id, p.query_id):
                if side not in known:
                    raise DataError(f"{self.name}: pair {p.pair_id} refers to unknown image {side!r}")
            if np.isinf(p.gt_px) or (unknown and not np.isnan(p.gt_px)):
                bad = p if np.isinf(p.gt_px) else unknown[0]
                raise DataError(f"{self.name}: pair {bad.pair_id} has a non-finite ground-truth shift")

    @property
    def has_ground_truth(self) -> bool:
        """False when the pairs carry no ground truth (gt_px NaN: they are aligned, not scored), and when there is no
        pair at all (a recording without its ground-truth file: nothing to score)."""
        return bool(self.pairs) and not any(np.isnan(p.gt_px) for p in self.pairs)

    def record(self, image_id: str) -> ImageRecord:
        return self._by_id()[image_id]

    def _by_id(self) -> dict[str, ImageRecord]:
        cache = self.__dict__.get("_id_cache")
        if cache is None:
            cache = {r.image_id: r for r in self.records}
            self.__dict__["_id_cache"] = cache
        return cache

    @property
    def places(self) -> list[int]:
        return sorted({r.place for r in self.records})

    @property
    def traversals(self) -> list[int]:
        return sorted({r.traversal for r in self.records})


def dataset_name_of(root: str | Path) -> str:
    """The default name of a recording: its root folder's name (filesystem-safe), so that two recordings never share
    a results folder unless a name is given."""
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(os.path.abspath(root)).name).strip("._")
    return name or "folders"


def existing_root(root: str | Path) -> Path:
    """A loader's ``dataset.loader.root``, refused in one line naming the key when it is no folder (rather than a
    later "file is missing" about something inside it)."""
    path = Path(root)
    if not path.is_dir():
        raise DataError(f"dataset.loader.root={root}: {'not a folder' if path.exists() else 'folder does not exist'}")
    return path
