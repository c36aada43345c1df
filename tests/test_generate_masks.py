"""The mask-generation driver (landmarks.masks.generate) on a stand-in method and rectified artifact, and the
per-method metrics file (landmarks.artifacts.metrics). The generate_masks stage end to end: test_pipeline_e2e.py."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from landmarks.artifacts import ArtifactError, Layout
from landmarks.data.records import ImageRecord
from landmarks.data.split import Fold
from landmarks.masks.base import MaskJob, MaskResult
from landmarks.masks.generate import GALLERY_IMAGES, generate_masks, mask_metrics

H, W = 8, 16


@dataclass
class StandIn:
    """What the driver reads of a rectified artifact: folds, records, images and (optionally) labels."""

    folds: list[Fold]
    records: list[ImageRecord]
    labelled: bool = False

    @property
    def record_by_id(self):
        return {r.image_id: r for r in self.records}

    def image(self, image_id):
        return np.full((H, W, 3), 10 * self.record_by_id[image_id].place, np.uint8)

    def has_labels(self):
        return self.labelled

    def labels(self, image_id):
        labels = np.zeros((H, W), np.int32)
        labels[: H // 2, : W // 2] = 2  # static structure in the upper-left quarter
        labels[: H // 2, W // 2:] = 1000  # a dynamic object in the upper-right one
        return labels


class LeftHalf:
    """One job per place that has two visits (a place seen once is skipped), a mask on each image's left half."""

    def plan(self, records):
        by_place = {}
        for r in records:
            by_place.setdefault(r.place, []).append(r.image_id)
        return [MaskJob(tuple(ids)) for ids in by_place.values() if len(ids) > 1]

    def run(self, job, images, records):
        mask = np.zeros((1, H, W), bool)
        mask[0, :, : W // 2] = True
        table = pd.DataFrame({"place": [records[job.targets[0]].place]})
        return MaskResult({t: mask.copy() for t in job.targets}, table)


def records_of(places_visits):
    return [ImageRecord(f"p{p}_t{t}", p, t, float(t)) for p, visits in places_visits for t in range(visits)]


def test_every_chosen_image_gets_masks_and_a_skipped_one_none():
    records = records_of([(0, 2), (1, 2), (2, 1)])  # place 2 seen once: skipped
    rect = StandIn([Fold(0, tuple(r.image_id for r in records), ())], records)
    out = generate_masks(LeftHalf(), rect, "left")
    (fold,) = out.folds
    assert fold.index == 0 and fold.skipped == ["p2_t0"]
    assert sorted(fold.masks) == sorted(r.image_id for r in records)
    assert fold.masks["p2_t0"].shape == (0, H, W) and fold.masks["p0_t1"].shape == (1, H, W)
    assert sorted(fold.table["place"]) == [0, 1] and set(fold.seconds) == {"p0_t0", "p0_t1", "p1_t0", "p1_t1"}
    m = out.metrics
    assert (m["n_images"], m["n_skipped"], m["n_masks"], m["masks_per_image"]) == (5, 1, 4, 1.0)
    assert m["area_fraction"]["median"] == 0.5 and m["area_fraction_over_third"] == 1.0
    assert "precision" not in m  # no ground-truth labels
    assert out.gallery.ndim == 3 and out.gallery.shape[2] == 3


def test_max_images_limits_the_targets_per_fold_and_the_rest_stays_context():
    records = records_of([(p, 4) for p in range(4)])
    ids = tuple(r.image_id for r in records)
    rect = StandIn([Fold(0, ids[:8], ()), Fold(1, ids[8:], ())], records)
    out = generate_masks(LeftHalf(), rect, "left", max_images=3)
    assert [f.index for f in out.folds] == [0, 1]
    assert [len(f.masks) for f in out.folds] == [3, 3] and out.metrics["n_images"] == 6
    assert set(out.folds[0].masks) <= set(ids[:8]) and set(out.folds[1].masks) <= set(ids[8:])


def test_mask_quality_on_the_upper_half_where_labels_exist():
    records = records_of([(0, 2)])
    rect = StandIn([Fold(0, ("p0_t0", "p0_t1"), ())], records, labelled=True)
    m = generate_masks(LeftHalf(), rect, "left").metrics
    # The left-half mask: a quarter of it on static structure (the upper-left), none on the dynamic object.
    assert m["precision"] == 0.5 and m["recall"] == 1.0 and m["dynamic_fraction"] == 0.0


def test_mask_metrics_of_nothing_are_zero_or_none():
    m = mask_metrics(StandIn([], []), {}, {}, ["a"])
    assert (m["n_images"], m["n_skipped"], m["masks_per_image"], m["seconds_per_image"]) == (1, 1, 0.0, 0.0)
    assert m["area_fraction"] == {"p10": None, "median": None, "p90": None, "max": None}


def test_gallery_shows_at_most_a_few_images():
    records = records_of([(p, 2) for p in range(10)])
    rect = StandIn([Fold(0, tuple(r.image_id for r in records), ())], records)
    few = generate_masks(LeftHalf(), rect, "left").gallery
    one = generate_masks(LeftHalf(), StandIn([Fold(0, ("p0_t0", "p0_t1"), ())], records), "left").gallery
    assert few.shape[0] > one.shape[0] and GALLERY_IMAGES == 8


def layout_at(root: Path) -> Layout:
    names = {"masks": "masks", "models": "models", "seeds": "seeds", "metrics": "metrics.json"}
    return Layout(root, names, 0, "none")


def test_method_metrics_merges_masks_and_detector_figures(tmp_path):
    from landmarks.artifacts.metrics import method_metrics

    layout = layout_at(tmp_path)
    layout.masks_of("m").mkdir(parents=True)
    layout.model_of("m").mkdir(parents=True)
    (layout.masks_of("m") / "metrics.json").write_text(json.dumps(
        {"precision": 0.5, "recall": None, "n_images": 3, "n_masks": 9, "area_fraction": {"median": 0.2}}))
    (layout.model_of("m") / "metrics.json").write_text(json.dumps(
        {"0": {"final": {"bbox_map": 0.1, "loss": 3.0}}}))
    assert method_metrics(layout, ["m"]) == {
        "masks": {"m": {"precision": 0.5, "n_images": 3, "area_fraction_median": 0.2}},
        "detector": {"m": {"seed0": {"0": {"bbox_map": 0.1}}}},
        "detector_over_seeds": {"m": {"bbox_map": {"mean": 0.1}}},
    }
    # a second seed, two folds, mAP per condition: each seed's fold mean, then mean and sd over the seeds
    layout.for_seed(1).model_of("m").mkdir(parents=True)
    (layout.for_seed(1).model_of("m") / "metrics.json").write_text(json.dumps(
        {"0": {"final": {"bbox_map": 0.2}, "final_by_condition": {"night": {"bbox_map": 0.05, "n_images": 2}}},
         "1": {"final": {"bbox_map": 0.4}}}))
    got = method_metrics(layout, ["m"], seeds=[0, 1])
    assert got["detector"]["m"]["seed1"]["0"]["by_condition"] == {"night": {"bbox_map": 0.05}}
    assert got["detector_over_seeds"]["m"]["bbox_map"] == pytest.approx({"mean": 0.2, "sd": 0.1 * 2 ** 0.5})
    (layout.model_of("m") / "metrics.json").write_text("{not json")
    with pytest.raises(ArtifactError, match="models/m/metrics.json: unreadable metrics"):
        method_metrics(layout, ["m"])
    with pytest.raises(ArtifactError, match=r"masks/other/metrics.json: missing; run `python -m stages.generate_masks "
                                            r"\+method=other` first"):
        method_metrics(layout, ["other"])
    with pytest.raises(ArtifactError, match=r"seeds/2/models/m/metrics.json: missing; run `python -m stages.train "
                                            r"\+method=m seed=2` first"):
        method_metrics(layout, ["m"], seeds=[1, 2])
