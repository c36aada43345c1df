"""Splits never train on an evaluation query image, and every pair is evaluated exactly once."""

from __future__ import annotations

import re

import numpy as np
import pytest

from landmarks.data.records import DataError, Dataset, ImageRecord, Pair
from landmarks.data.split import PlaceFolds, TemporalCut, check_folds, spread_subset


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
    with pytest.raises(DataError, match=r"^grid: 5 traversal\(s\) \(0, 1, 2, 3, 4\) cannot hold out "
                                        r"dataset.split.n_eval_traversals=5 for evaluation: it needs more traversals"):
        TemporalCut(n_eval_traversals=5)(grid_dataset())
    named = grid_dataset(n_traversals=1)
    named.meta["traversals"] = ["a"]
    with pytest.raises(DataError, match=r"^grid: 1 traversal\(s\) \(a\) cannot hold out "
                                        r"dataset.split.n_eval_traversals=1 for evaluation"):
        TemporalCut(n_eval_traversals=1)(named)


def test_place_folds_need_enough_places():
    with pytest.raises(DataError, match=r"^grid: 2 place\(s\) cannot make dataset.split.n_folds=3 folds"):
        PlaceFolds(n_folds=3)(grid_dataset(n_places=2))


@pytest.mark.parametrize("value", [0, -1, "abc", 1.5, True])
def test_spread_subset_refuses_a_bad_max_train_images_in_one_line(value):
    records = grid_dataset().records
    with pytest.raises(DataError, match=rf"^dataset.max_train_images={re.escape(repr(value))}: expected an integer "
                                        r">= 1, or null for all images$"):
        spread_subset(records, value)
    assert len(spread_subset(records, 1)) == 1 and len(spread_subset(records, None)) == len(records)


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


def test_generate_masks_refuses_a_bad_max_train_images_in_one_line(tmp_path):
    """The stage that reads dataset.max_train_images: one line naming the key and the value, no traceback."""
    from tiny import run_stage_inprocess

    run_stage_inprocess("rectify", tmp_path / "results")
    for value, shown in (("0", "0"), ("-1", "-1"), ("abc", "'abc'")):
        run = run_stage_inprocess("generate_masks", tmp_path / "results", "+method=optflow",
                                  f"dataset.max_train_images={value}", check=False)
        assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr[-2000:]
        assert run.error == (f"error: dataset.max_train_images={shown}: expected an integer >= 1, or null for all "
                             "images"), run.error
