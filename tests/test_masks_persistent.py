"""The persistent mask method (landmarks.masks.persistent) and its co-observation scorer on planted places: what
several conditions re-find is masked; a mover, a structure of one condition, the sky are not; two traversals give
the documented output; nothing but the training images and their times and conditions reaches the method."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np
import pytest
from confs import component

from landmarks.data.records import ImageRecord
from landmarks.data.split import Fold
from landmarks.masks.coobservation import Observed, persistent
from landmarks.masks.generate import generate_fold

H, W = 160, 320
STATIC = (slice(20, 75), slice(100, 180))      # a building: y, x at shift 0
DAY_ONLY = (slice(5, 38), slice(200, 250))     # a poster up by day only
SHIFTS = (0, 7, -5, 12, -9, 4)                 # the camera's heading per traversal: the consensus
# a parked car somewhere else each time, at least 21 px off the consensus between any two traversals
MOVER_X = (0, 240, 40, 275, 15, 205)
CAR = (slice(40, 75), 40)
CONDITIONS = ("day", "day", "night", "night", "twilight", "twilight")
LIGHT = {"day": 1.0, "twilight": 0.75, "night": 0.5}


def texture(seed: int, h: int, w: int) -> np.ndarray:
    t = cv2.GaussianBlur(np.random.default_rng(seed).random((h, w)), (0, 0), 1.2)
    return ((t - t.min()) / (t.max() - t.min()) * 255).astype(np.float64)


def place_images(conditions=CONDITIONS, shifts=SHIFTS, mover=True, day_only=True):
    """One place seen in ``len(conditions)`` traversals: a plain sky with a slight gradient, a textured building,
    optionally a mover and a structure present only by day; everything static moves by the traversal's shift."""
    building, poster, car = texture(1, 55, 80), texture(2, 33, 50), texture(3, 35, 40)
    images, records = {}, []
    for t, (condition, dx) in enumerate(zip(conditions, shifts)):
        img = np.tile(np.linspace(200, 170, H)[:, None, None], (1, W, 3))
        ys, xs = STATIC
        img[ys, xs.start + dx:xs.stop + dx] = building[..., None] * [0.9, 0.5, 0.4]
        if day_only and condition == "day":
            ys, xs = DAY_ONLY
            img[ys, xs.start + dx:xs.stop + dx] = poster[..., None] * [0.3, 0.4, 0.9]
        if mover:
            img[CAR[0], MOVER_X[t]:MOVER_X[t] + CAR[1]] = car[..., None] * [0.5, 0.9, 0.5]
        image_id = f"p0_t{t}"
        images[image_id] = np.clip(img * LIGHT[condition], 0, 255).astype(np.uint8)
        records.append(ImageRecord(image_id, 0, t, 1.7e9 + 7200 * t, condition))
    return images, records


def method(**changes):
    """conf's persistent method (SIFT's matching rules) with a few settings changed for these small places."""
    return dataclasses.replace(component("method", "persistent"), **{"min_area": 200, **changes})


def masks_of(m, images, records):
    job = m.plan(records)[0]
    return m.run(job, images, {r.image_id: r for r in records})


def box(region, dx, shape=(H, W)):
    ys, xs = region
    out = np.zeros(shape, bool)
    out[ys, xs.start + dx:xs.stop + dx] = True
    return out


def covered(masks, region):
    union = masks.any(axis=0) if len(masks) else np.zeros(region.shape, bool)
    return (union & region).sum() / region.sum()


def test_a_structure_seen_under_three_conditions_is_masked_and_a_mover_is_not():
    images, records = place_images()
    result = masks_of(method(min_refound=0.2), images, records)
    for t, record in enumerate(records):
        masks = result.masks[record.image_id]
        assert covered(masks, box(STATIC, SHIFTS[t])) > 0.5, record
        car = np.zeros((H, W), bool)
        car[CAR[0], MOVER_X[t]:MOVER_X[t] + CAR[1]] = True
        assert covered(masks, car & ~box(STATIC, SHIFTS[t])) < 0.1, record
    # with the consensus rule opened (every match counts, whatever its shift) the mover is masked: the rule removes it
    opened = masks_of(method(min_refound=0.2, inlier_px=1000.0), images, records)
    for t, record in enumerate(records):
        car = np.zeros((H, W), bool)
        car[CAR[0], MOVER_X[t]:MOVER_X[t] + CAR[1]] = True
        assert covered(opened.masks[record.image_id], car) > 0.5, record


def test_a_structure_of_one_condition_is_not_masked():
    """The poster is re-found in the other day traversal (1 of 5: enough for min_refound 0.2) but seen by day only:
    one condition, against min_conditions 2."""
    images, records = place_images()
    m = method(min_refound=0.2)
    result = masks_of(m, images, records)
    for t in (0, 1):
        masks = result.masks[records[t].image_id]
        assert covered(masks, box(DAY_ONLY, SHIFTS[t])) < 0.1
    # with conditions as no evidence (min_conditions 1) the same poster is masked: the rule, not chance, removed it
    loose = masks_of(dataclasses.replace(m, min_conditions=1), images, records)
    assert covered(loose.masks[records[0].image_id], box(DAY_ONLY, SHIFTS[0])) > 0.5


def test_two_traversals_keep_the_inliers_of_their_one_pair():
    """The documented two-traversal output: co-observation is one pair, so every inlier of its vote is a seed
    whatever ``min_refound``; summer against winter, or one condition only (the cap), the structure is masked."""
    for conditions in (("day", "night"), ("day", "day")):
        images, records = place_images(conditions, SHIFTS[:2], mover=False, day_only=False)
        result = masks_of(method(min_refound=1.0), images, records)
        for t, record in enumerate(records):
            assert covered(result.masks[record.image_id], box(STATIC, SHIFTS[t])) > 0.5, conditions
        assert list(result.table.seeds > 0) == [True, True]


def test_a_place_seen_once_gets_no_job():
    images, records = place_images(("day",), (0,))
    assert method().plan(records) == []


def test_deterministic():
    images, records = place_images()
    m = method(min_refound=0.2)
    first, second = masks_of(m, images, records), masks_of(m, images, records)
    assert first.masks.keys() == second.masks.keys()
    assert all(np.array_equal(first.masks[k], second.masks[k]) for k in first.masks)
    assert first.table.equals(second.table)


def test_the_scorer_counts_conditions_and_caps_them_at_the_place():
    found = np.array([[True, True, False], [True, False, False], [False, False, False]])
    observed = Observed(np.zeros((3, 2)), found, ("day", "night", "night"))
    assert observed.refound.tolist() == [2, 1, 0]
    assert observed.distinct_conditions("day").tolist() == [2, 1, 1]
    assert persistent(observed, "day", min_refound=0.3, min_conditions=2).tolist() == [True, False, False]
    # a place seen by day only cannot prove two conditions: the need is capped at one
    same = Observed(np.zeros((3, 2)), found, ("day", "day", "day"))
    assert persistent(same, "day", min_refound=0.3, min_conditions=2).tolist() == [True, True, False]
    # unlabelled traversals count as one condition
    blank = Observed(np.zeros((3, 2)), found, (None, None, None))
    assert blank.distinct_conditions(None).tolist() == [1, 1, 1]


@dataclass
class Place:
    """A rectified stand-in that fails loudly on what the method must never see: the evaluation images, the world's
    labels and the pairs' ground truth."""

    images: dict
    records: list
    train: tuple

    @property
    def folds(self):
        return [Fold(0, self.train, (0,))]

    @property
    def record_by_id(self):
        return {r.image_id: r for r in self.records}

    def image(self, image_id):
        if image_id not in self.train:
            raise AssertionError(f"evaluation image {image_id} read")
        return self.images[image_id]

    def has_labels(self):
        return False

    def labels(self, image_id):
        raise AssertionError("world labels read")

    @property
    def pairs(self):
        raise AssertionError("ground-truth shifts read")


def test_no_evaluation_image_label_or_ground_truth_reaches_the_method():
    images, records = place_images()
    extra_id = "p0_t6"  # a held-out query of the same place: its picture would change the evidence
    images[extra_id] = images["p0_t0"].copy()
    records = records + [ImageRecord(extra_id, 0, 6, 1.7e9 + 7200 * 6, "day")]
    train = tuple(r.image_id for r in records[:-1])
    rect = Place(images, records, train)
    masks, _, _, skipped = generate_fold(method(min_refound=0.2), rect, train, None, 1, "test")
    assert set(masks) == set(train) and not skipped
    # the same masks as from the training images alone: the held-out image was neither read nor counted
    alone = masks_of(method(min_refound=0.2), {k: images[k] for k in train}, records[:-1])
    assert all(np.array_equal(masks[k], alone.masks[k]) for k in train)


def test_the_matcher_is_an_aligner_of_the_project():
    """conf hands the method a baseline aligner's own settings (one source for its matching rules)."""
    from confs import composed

    cfg = composed("+method=persistent")
    assert cfg.method.features.name == "sift" and cfg.method.features.role == "baseline"
    assert cfg.method.impl.matcher == cfg.method.features.impl


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="keep_top"):
        method(keep_top=0.0)
    with pytest.raises(ValueError, match="min_refound"):
        method(min_refound=1.5)


@pytest.mark.slow
def test_the_stage_scores_the_masks_and_the_detections_against_the_world(tiny, tmp_path):
    """On the tiny world: generate_masks +method=persistent writes masks with the instance recall per condition
    beside precision, and the infer stage's detections come with their scores against the world's labels."""
    import json
    import shutil

    from tiny import TINY, run_stage_inprocess

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    run = run_stage_inprocess("generate_masks", results, "+method=persistent", world=TINY)
    assert run.returncode == 0, run.stderr
    metrics = json.loads((results / "synthetic" / "masks" / "persistent" / "metrics.json").read_text())
    assert 0 <= metrics["precision"] <= 1 and 0 <= metrics["instance_recall"] <= 1
    assert set(metrics["instance_recall_by_condition"]) >= {"night"}
    table = (results / "synthetic" / "masks" / "persistent" / "tables" / "fold0.csv").read_text().splitlines()
    assert table[0] == "place,image_id,condition,keypoints,seeds,masks,mean_refound" and len(table) > 1
    world = json.loads((results / "synthetic" / "seeds" / "0" / "detections" / "optflow" / "world_labels.json")
                       .read_text())
    assert {"all", "day"} <= set(world) and world["all"]["n_images"] > 0 and 0 <= world["all"]["recall"] <= 1
