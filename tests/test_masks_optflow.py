from functools import partial

import cv2
import numpy as np
import pytest

from landmarks.data.records import DataError, ImageRecord
from landmarks.masks.base import MaskJob, unplanned
from landmarks.masks.optflow import OptFlowMasks, motion_image, motion_levels, quantise_levels, segment_by_colour
from landmarks.masks.refine import Refinement

# conf/method/optflow.yaml's refinement: the default one without morphology.
OptFlow = partial(OptFlowMasks, refine=Refinement(radius=0))

H, W = 80, 160


def texture(seed, h=H, w=W + 40):
    rng = np.random.default_rng(seed)
    t = cv2.GaussianBlur(rng.random((h, w)) * 255, (0, 0), 1.5)
    t = cv2.normalize(t, None, 0, 255, cv2.NORM_MINMAX)
    return np.repeat(t[..., None], 3, axis=2).astype(np.uint8)


def two_planes(left_shift, right_shift):
    """Left half shows one textured plane, right half another; each scrolled by its own shift."""
    left, right = texture(1), texture(2)
    img = np.empty((H, W, 3), np.uint8)
    img[:, : W // 2] = left[:, 10 + left_shift : 10 + left_shift + W // 2]
    img[:, W // 2 :] = right[:, 10 + right_shift + W // 2 : 10 + right_shift + W]
    return img


def test_quantise_levels():
    assert quantise_levels(np.array([0.0, 25.5, 25.6, 255.0]), 10).tolist() == [0, 0, 1, 9]


def test_direction_bins_are_circular_and_centred_on_zero():
    flow = np.zeros((1, 4, 2), np.float32)
    flow[0, :, 0] = 1.0
    flow[0, :, 1] = [-0.05, 0.05, 0.0, 0.0]  # just below / above 0 rad, and exactly 0
    flow[0, 3] = (-1.0, 0.0)  # pi
    direction, _ = motion_levels(flow, 10, "full")
    assert direction.tolist() == [[0, 0, 0, 5]]
    literal, _ = motion_levels(flow, 10, "image")  # min-max: the wrap splits near-zero motion
    assert literal[0, 0] != literal[0, 1]


def test_motion_image_colours_are_distinct_per_level_pair():
    d, m = np.meshgrid(np.arange(10), np.arange(10))
    hsv = motion_image(d, m, 10)
    assert len(np.unique(hsv.reshape(-1, 3), axis=0)) == 100
    assert len(segment_by_colour(hsv)) == 100


def test_two_planes_at_different_speeds_give_two_regions():
    i0, i1 = two_planes(0, 0), two_planes(2, 8)  # left plane moves 2 px, right 8 px
    masks = OptFlow().run(MaskJob(("a",), ("b",)), {"a": i0, "b": i1}, {}).masks["a"]
    assert masks.shape == (2, H, W) and masks.dtype == bool
    assert not masks[:, H // 2 :].any()
    halves = np.zeros((2, H, W), bool)
    halves[0, : H // 2, : W // 2] = True
    halves[1, : H // 2, W // 2 :] = True
    # Each mask lies in one half, and each half has its own mask covering most of it.
    inside = np.array([[(m & h).sum() / m.sum() for h in halves] for m in masks])
    assert sorted(inside.argmax(axis=1)) == [0, 1] and inside.max(axis=1).min() > 0.95
    assert all(max((m & h).sum() / (m | h).sum() for m in masks) > 0.7 for h in halves)


def test_plan_uses_next_place_and_previous_for_the_last():
    recs = [ImageRecord(f"t{t}_p{p}", p, t, 10.0 * p) for t in range(2) for p in (0, 1, 3)]
    recs.append(ImageRecord("t2_p0", 0, 2, 0.0))  # a traversal of a single image
    jobs = OptFlow().plan(recs)
    pairs = {j.targets[0]: j.context[0] for j in jobs}
    assert pairs["t0_p0"] == "t0_p1" and pairs["t0_p1"] == "t0_p3" and pairs["t0_p3"] == "t0_p1"
    assert unplanned(recs, jobs) == ["t2_p0"]


def test_flat_images_give_no_masks_and_bad_sizes_raise():
    flat = np.full((H, W, 3), 100, np.uint8)
    out = OptFlow(refine=Refinement(radius=0, max_area_fraction=0.5)).run(MaskJob(("a",), ("b",)), {"a": flat, "b": flat}, {})
    assert out.masks["a"].shape == (0, H, W)
    with pytest.raises(DataError, match="'a'.*'b'"):
        OptFlow().run(MaskJob(("a",), ("b",)), {"a": flat, "b": flat[:, :100]}, {})
