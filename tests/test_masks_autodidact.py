from functools import partial

import numpy as np
import pytest

from landmarks.data.records import DataError, ImageRecord
from landmarks.masks.autodidact import (
    AutodidactMasks,
    accumulator,
    accumulator_image,
    backproject,
    blob_pairs,
    detect_blobs,
    quantise,
)
from landmarks.masks.base import MaskJob, unplanned
from landmarks.masks.refine import Refinement

# The refinement of conf/method/refine/default.yaml (Refinement's defaults).
Autodidact = partial(AutodidactMasks, refine=Refinement(), colours=32)

H, W = 80, 160
RECT = (slice(10, 40), slice(30, 90))


def scene(sky, rect, seed):
    """Sky with a rectangular 'building' over a ground half, with mild noise."""
    rng = np.random.default_rng(seed)
    img = np.full((H, W, 3), sky, float)
    img[RECT] = rect
    img[H // 2 :] = (90, 80, 60)
    return np.clip(img + rng.normal(0, 6, img.shape), 0, 255).astype(np.uint8)


def test_quantise_bins():
    assert quantise(np.array([0, 7, 8, 255], np.uint8), 32).tolist() == [0, 0, 1, 31]


def test_accumulator_by_hand():
    p = np.array([[0, 1, 1], [2, 0, 1]])
    q = np.array([[0, 0, 1], [2, 2, 1]])
    expected = np.array([[1, 0, 1], [1, 2, 0], [0, 0, 1]])  # pairs (0,0) (1,0) (1,1) (2,2) (0,2) (1,1)
    assert np.array_equal(accumulator(p, q, 3), expected)


def test_accumulator_image_keeps_sparse_peaks():
    acc = np.zeros((32, 32), np.int64)
    acc[5, 20], acc[25, 25] = 300, 5000  # > 99 % of cells empty: clip level from non-empty cells
    img = accumulator_image(acc, clip_percent=1.0, blur_sigma=1.0)
    assert img.dtype == np.uint8 and img.max() == 255
    assert img[5, 20] > 200 and img[25, 25] > 200  # clipping evens the peaks out


def test_blob_backprojects_to_its_pixels():
    p = np.full((40, 40), 25)
    q = np.full((40, 40), 25)
    region = np.zeros((40, 40), bool)
    region[5:15, 8:30] = True
    p[region], q[region] = 5, 20  # this region changed colour 5 -> 20
    acc_img = accumulator_image(accumulator(p, q, 32))
    blobs = detect_blobs(acc_img, Autodidact().blob_params())
    centres = {(round(x), round(y)) for x, y, _ in blobs}
    assert centres == {(20, 5), (25, 25)}  # x = Q's colour (column), y = P's colour (row)
    blob = next(b for b in blobs if round(b[0]) == 20)
    assert np.array_equal(backproject(blob_pairs(blob, 32), p, q), region)


def test_blob_pairs_disc():
    pairs = blob_pairs(np.array([3.0, 2.0, 1.0]), 6)
    assert set(zip(*np.nonzero(pairs))) == {(2, 3), (1, 3), (3, 3), (2, 2), (2, 4)}
    assert blob_pairs(np.array([1.0, 1.0, 0.0]), 4).sum() == 1  # tiny blob: its centre cell


def test_changed_building_becomes_a_mask():
    a = scene((200, 200, 210), (150, 40, 40), 0)
    b = scene((140, 140, 150), (90, 20, 20), 1)
    masks = Autodidact().run(MaskJob(("a",), ("b",)), {"a": a, "b": b}, {}).masks["a"]
    assert masks.dtype == bool and masks.shape[1:] == (H, W)
    assert not masks[:, H // 2 :].any()  # the ground is cut away
    truth = np.zeros((H, W), bool)
    truth[RECT] = True
    best = max((m & truth).sum() / (m | truth).sum() for m in masks)
    assert best > 0.9


def test_max_area_fraction_can_leave_no_masks():
    flat = np.full((H, W, 3), 128, np.uint8)
    job = MaskJob(("a",), ("b",))
    assert Autodidact().run(job, {"a": flat, "b": flat}, {}).masks["a"].shape == (1, H, W)
    out = Autodidact(refine=Refinement(max_area_fraction=0.5)).run(job, {"a": flat, "b": flat}, {}).masks["a"]
    assert out.shape == (0, H, W) and out.dtype == bool


def records():
    recs = [ImageRecord(f"p{p}_t{t}", p, t, 1000.0 * t + p) for p in range(2) for t in range(3)]
    return recs + [ImageRecord("p2_t0", 2, 0, 2.0)]  # a place seen once


def test_plan_pairs_nearest_traversals_and_skips_single_visits():
    recs = records()
    jobs = Autodidact(partners=1).plan(recs)
    assert len(jobs) == 6 and unplanned(recs, jobs) == ["p2_t0"]
    by_target = {j.targets[0]: j.context for j in jobs}
    assert by_target["p0_t0"] == ("p0_t1",) and by_target["p0_t2"] == ("p0_t1",)
    assert by_target["p1_t1"] == ("p1_t0",)  # tie in time: lower traversal
    assert all(len(j.context) == 2 for j in Autodidact(partners=5).plan(recs))


def test_random_pairing_is_seeded():
    recs = records()
    plan = Autodidact(pairing="random", seed=3).plan(recs)
    assert plan == Autodidact(pairing="random", seed=3).plan(recs)
    for job in plan:
        assert job.context[0][:2] == job.targets[0][:2] and job.context != job.targets


def test_different_sizes_raise_data_error():
    images = {"a": np.zeros((80, 160, 3), np.uint8), "b": np.zeros((60, 160, 3), np.uint8)}
    with pytest.raises(DataError, match="'a'.*'b'"):
        Autodidact().run(MaskJob(("a",), ("b",)), images, {})


def test_blob_grouping_distance():
    # Two colour changes 5 cells apart in a 32-colour accumulator. OpenCV's default minDistBetweenBlobs (10)
    # groups them into one blob placed between them; a smaller distance keeps them apart.
    p = np.full((40, 40), 25)
    q = np.full((40, 40), 25)
    p[5:15, 5:30], q[5:15, 5:30] = 5, 20
    p[20:30, 5:30], q[20:30, 5:30] = 10, 20
    acc_img = accumulator_image(accumulator(p, q, 32))
    near = lambda blobs: sorted((round(x), round(y)) for x, y, _ in blobs if y < 20)
    merged = detect_blobs(acc_img, Autodidact(min_dist_between_blobs=10).blob_params())
    assert near(merged) == [(20, 8)]
    assert backproject(blob_pairs(merged[merged[:, 1] < 20][0], 32), p, q).sum() == 0  # pairs nobody has
    apart = detect_blobs(acc_img, Autodidact(min_dist_between_blobs=2).blob_params())
    assert near(apart) == [(20, 5), (20, 10)]


def test_no_blobs_gives_empty_masks():
    a, b = scene((200, 200, 210), (150, 40, 40), 0), scene((140, 140, 150), (90, 20, 20), 1)
    method = Autodidact(min_inertia_ratio=1.01)  # inertia ratios are <= 1: every blob is rejected
    out = method.run(MaskJob(("a",), ("b",)), {"a": a, "b": b}, {}).masks["a"]
    assert out.shape == (0, H, W) and out.dtype == bool


def test_bad_blob_thresholds_fail_at_construction():
    with pytest.raises(ValueError, match="min_threshold"):
        Autodidact(min_threshold=251)
