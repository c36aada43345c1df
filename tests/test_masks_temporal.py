from functools import partial

import cv2
import numpy as np
import pytest

from landmarks.data.records import DataError, ImageRecord
from landmarks.masks.base import MaskJob, unplanned
from landmarks.masks.refine import Refinement
from landmarks.masks.temporal import TemporalMasks, draw_squares

# The study's period band and no morphology; each place's first traversal tracked; 500 features per image.
Temporal = partial(TemporalMasks, refine=Refinement(radius=0), reference=None, period_min=12600.0, period_max=43200.0,
                   n_features=500)

H, W = 160, 320
A = (slice(25, 55), slice(65, 95))  # a patch that comes and goes with a 12 h period
B = (slice(25, 55), slice(205, 235))  # a patch that is always there
EPOCH = 1.7e9


def patch(seed, n=30):
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur((rng.random((n, n)) > 0.5) * 255.0, (0, 0), 1.0)


def place_series(n=16, seed=3):
    """One place seen n times at irregular times over 3 days (the first at a time when A is visible)."""
    times = np.sort(np.random.default_rng(seed).uniform(0, 3 * 86400, n))
    times[0] = 0.0
    background = np.tile(np.linspace(90, 140, W)[None, :], (H, 1))
    records, images, visible = [], {}, []
    for k, t in enumerate(times):
        img = background.copy()
        visible.append(np.cos(2 * np.pi * t / 43200) > 0)
        if visible[-1]:
            img[A] = patch(1)
        img[B] = patch(2)
        image_id = f"p0_t{k}"
        images[image_id] = np.repeat(np.clip(img, 0, 255).astype(np.uint8)[..., None], 3, axis=2)
        records.append(ImageRecord(image_id, 0, k, EPOCH + t))
    return records, images, np.array(visible)


def test_draw_squares_clips_at_the_border():
    m = draw_squares((20, 30), np.array([[1.0, 1.0], [20.0, 10.0]]), 6)
    assert m[0:4, 0:4].all() and m[7:13, 17:23].all() and m.sum() == 16 + 36


def test_periodic_patch_is_masked_and_the_constant_one_is_not():
    records, images, visible = place_series()
    method = Temporal()
    (job,) = method.plan(records)
    result = method.run(job, images, {r.image_id: r for r in records})
    a = np.zeros((H, W), bool)
    a[A] = True
    for r, seen in zip(records, visible):
        masks = result.masks[r.image_id]
        assert masks.dtype == bool and masks.shape[1:] == (H, W)
        if seen:
            assert len(masks) == 1 and (masks[0] & a).sum() / (masks[0] | a).sum() > 0.8
        else:
            assert len(masks) == 0

    table = result.table
    assert {"place", "feature_id", "x", "y", "gamma_0", "amplitude_1", "phase_1", "period_1",
            "amplitude_2", "phase_2", "period_2", "kept"} <= set(table.columns)
    kept = table[table.kept]
    assert len(kept) > 5 and (kept.x < 100).all()  # only features of patch A
    assert np.allclose(kept[["period_1", "period_2"]].max(axis=1), 43200)
    assert (table.x > 200).any() and not table[table.x > 200].kept.any()  # B was fitted, then dropped


def test_vertical_limit_rejects_shifted_matches():
    records, images, _ = place_series(n=3)
    ref = images["p0_t0"]
    sideways = np.roll(ref, 12, axis=1)
    down = np.roll(ref, 12, axis=0)  # 12 px > max_dy (10 at 640 wide -> 5 px here)
    seen, where = Temporal().track([ref, sideways, down], 0)
    assert seen[:, 1].mean() > 0.8 and not seen[:, 2].any()
    ok = seen[:, 1]
    assert np.allclose(where[ok, 1, 0] - where[ok, 0, 0], 12, atol=0.5)


def test_orb_and_reference_traversal():
    records, images, _ = place_series(n=6)
    method = Temporal(detector="orb", reference=2)
    result = method.run(method.plan(records)[0], images, {r.image_id: r for r in records})
    assert set(result.table.reference_id) <= {"p0_t2"}
    assert all(m.shape[1:] == (H, W) for m in result.masks.values())


def test_plan_skips_places_with_one_traversal():
    records, _, _ = place_series(n=3)
    lonely = ImageRecord("p1_t0", 1, 0, EPOCH)
    jobs = Temporal().plan(records + [lonely])
    assert [j.targets for j in jobs] == [("p0_t0", "p0_t1", "p0_t2")]
    assert unplanned(records + [lonely], jobs) == ["p1_t0"]


def test_featureless_place_gives_empty_masks_and_table():
    records, _, _ = place_series(n=3)
    flat = {r.image_id: np.full((H, W, 3), 90, np.uint8) for r in records}
    result = Temporal().run(MaskJob(tuple(flat)), flat, {r.image_id: r for r in records})
    assert all(m.shape == (0, H, W) for m in result.masks.values())
    assert len(result.table) == 0


def test_different_sizes_raise_data_error():
    records, images, _ = place_series(n=2)
    images["p0_t1"] = images["p0_t1"][:100]
    with pytest.raises(DataError, match="'p0_t0'.*'p0_t1'"):
        Temporal().run(MaskJob(("p0_t0", "p0_t1")), images, {r.image_id: r for r in records})
