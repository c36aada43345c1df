"""COCO mask files, mask quality against ground truth, training subsets and job restriction."""

from __future__ import annotations

import numpy as np
import pytest

from landmarks.data.records import DataError, ImageRecord
from landmarks.data.split import spread_subset
from landmarks.masks.base import MaskJob, restrict_targets
from landmarks.masks.coco import from_coco, to_coco
from landmarks.masks.quality import mask_quality, quality_ratios


def test_coco_round_trip_keeps_masks_and_negatives():
    m = np.zeros((2, 6, 8), bool)
    m[0, 1:3, 2:5] = True
    m[1, 4:, :2] = True
    doc = to_coco({"a": m, "b": np.zeros((0, 6, 8), bool)}, {"a": "images/a.png", "b": "images/b.png"})
    assert len(doc["images"]) == 2 and len(doc["annotations"]) == 2
    assert doc["annotations"][0]["bbox"] == [2.0, 1.0, 3.0, 2.0] and doc["annotations"][0]["area"] == 6
    back = from_coco(doc)
    assert np.array_equal(back["a"], m) and back["b"].shape == (0, 6, 8)


def test_corrupt_coco_names_the_source():
    with pytest.raises(DataError, match="fold0.json: not a valid COCO mask file"):
        from_coco({"images": [{"id": 1}], "annotations": []}, source="fold0.json")


def test_mask_quality_by_hand():
    static = np.zeros((4, 4), bool)
    static[:2] = True                      # 8 static pixels, all in the upper half
    dynamic = np.zeros((4, 4), bool)
    dynamic[2, :2] = True
    masks = np.zeros((2, 4, 4), bool)
    masks[0, 0, :] = True                  # 4 px on static
    masks[1, 2, :] = True                  # 2 px on dynamic, 2 on neither
    counts = mask_quality(masks, static, dynamic)
    r = quality_ratios(counts)
    assert r == {"precision": 4 / 8, "recall": 4 / 8, "dynamic_fraction": 2 / 8}


def test_spread_subset_covers_places_and_traversals():
    records = [ImageRecord(f"p{p}_t{t}", p, t, float(t)) for p in range(6) for t in range(10)]
    picked = spread_subset(records, 12)
    assert len(picked) == 12 == len(set(picked))
    by_id = {r.image_id: r for r in records}
    assert len({by_id[i].traversal for i in picked}) >= 6 and len({by_id[i].place for i in picked}) >= 5
    assert spread_subset(records, None) == spread_subset(records, 1000) and len(spread_subset(records, None)) == 60
    assert spread_subset(records, 12) == picked  # deterministic


def test_restrict_targets_moves_the_rest_to_context():
    jobs = [MaskJob(("a", "b", "c")), MaskJob(("d",), ("a",)), MaskJob(("e",))]
    out = restrict_targets(jobs, {"a", "d"})
    assert out == [MaskJob(("a",), ("b", "c")), MaskJob(("d",), ("a",))]
