"""Splits never train on an evaluation query image, and every pair is evaluated exactly once."""

from __future__ import annotations

import numpy as np
import pytest

from landmarks.data.records import DataError, Dataset, ImageRecord, Pair
from landmarks.data.split import PlaceFolds, TemporalCut, check_folds


def grid_dataset(n_places=6, n_traversals=5, all_pairs=False):
    records = tuple(ImageRecord(f"p{p:03d}_t{t:03d}", p, t, 1000.0 * t) for p in range(n_places) for t in range(n_traversals))
    pairs = []
    for p in range(n_places):
        for t in range(1, n_traversals):
            starts = range(t) if all_pairs else (0,)
            for s in starts:
                pairs.append(Pair(len(pairs), f"p{p:03d}_t{s:03d}", f"p{p:03d}_t{t:03d}", float(t - s)))
    return Dataset("grid", records, tuple(pairs), 8, 4, lambda i: np.zeros((4, 8, 3), np.uint8))


def test_temporal_cut_holds_out_the_last_traversals():
    ds = grid_dataset()
    (fold,) = TemporalCut(n_eval_traversals=2)(ds)
    train_traversals = {ds.record(i).traversal for i in fold.train_ids}
    assert train_traversals == {0, 1, 2}
    queries = {ds.record(ds.pairs[i].query_id).traversal for i in fold.eval_pair_ids}
    assert queries == {3, 4} and len(fold.eval_pair_ids) == 6 * 2
    check_folds(ds, [fold])


def test_temporal_cut_needs_enough_traversals():
    with pytest.raises(DataError, match="cannot hold out"):
        TemporalCut(n_eval_traversals=5)(grid_dataset())


def test_place_folds_cover_every_pair_once_without_leaks():
    ds = grid_dataset(n_places=5, all_pairs=True)
    folds = PlaceFolds(n_folds=2)(ds)
    assert sorted(i for f in folds for i in f.eval_pair_ids) == [p.pair_id for p in ds.pairs]
    check_folds(ds, folds)
    # Contiguous blocks: places 0-2 then 3-4.
    assert {ds.record(i).place for i in folds[0].train_ids} == {3, 4}


def test_check_folds_catches_a_leak():
    ds = grid_dataset()
    (fold,) = TemporalCut(1)(ds)
    leaky = type(fold)(0, fold.train_ids + (ds.pairs[fold.eval_pair_ids[0]].query_id,), fold.eval_pair_ids)
    with pytest.raises(DataError, match="trains on evaluation query"):
        check_folds(ds, [leaky])


def test_default_synthetic_protocol_holds_out_daylight_and_night_after_the_cut_and_never_trains_on_them():
    """conf/dataset/synthetic.yaml's schedule and split: the 04:00 night map, the last 8 traversals held out (both
    daylight and night queries among them), no held-out image in training, every held-out pair evaluated."""
    from pathlib import Path

    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from landmarks.data.split import check_folds

    conf = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf/dataset/synthetic.yaml")
    loader = OmegaConf.to_container(conf.loader, resolve=True)
    ds = instantiate({**loader, "n_places": 3})
    folds = instantiate(conf.split)(ds)
    check_folds(ds, folds)
    (fold,) = folds
    n = loader["n_traversals"]
    held = set(range(n - conf.split.n_eval_traversals, n))
    assert not {ds.record(i).traversal for i in fold.train_ids} & held
    assert {ds.record(i).traversal for i in fold.train_ids} == set(range(n)) - held
    cond = ds.meta["conditions"]
    by_id = {p.pair_id: p for p in ds.pairs}
    eval_pairs = [by_id[i] for i in fold.eval_pair_ids]
    assert {ds.record(p.query_id).traversal for p in eval_pairs} == held
    assert {cond[p.map_id] for p in eval_pairs} == {"night"}  # the map: Saturday 04:00
    assert {cond[p.query_id] for p in eval_pairs} >= {"day", "night"}  # both groups
    hours = {round(ds.record(p.query_id).time / 3600.0 % 24) for p in eval_pairs if cond[p.query_id] == "day"}
    assert {6, 8} <= hours  # Monday morning after the study's cut (Monday 05:00)
