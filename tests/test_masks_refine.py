import numpy as np
import pandas as pd
import pytest

from landmarks.data.records import DataError
from landmarks.masks.base import MaskJob, MaskResult, job_images, scale_area, scale_length
from landmarks.masks.refine import Refinement, close_open, combine_results, components, deduplicate, grabcut


def disc_scene(h=80, w=160, centre=(80, 30), r=15, seed=0):
    """A noisy bright disc on a dark noisy background, and the disc's true mask."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:h, :w]
    truth = (xx - centre[0]) ** 2 + (yy - centre[1]) ** 2 <= r**2
    img = np.where(truth[..., None], [220, 200, 60], [30, 40, 90]) + rng.normal(0, 8, (h, w, 3))
    return np.clip(img, 0, 255).astype(np.uint8), truth


def iou(a, b):
    return (a & b).sum() / (a | b).sum()


def test_scaling_rules():
    assert scale_length(40, 160) == 10
    assert scale_area(1500, 80, 160) == pytest.approx(1500 / 16)
    assert scale_area(1500, 240, 640) == pytest.approx(1125)


def test_close_open_fills_holes_and_removes_specks():
    m = np.zeros((40, 40), bool)
    m[10:30, 10:30] = True
    m[20, 20] = False  # pinhole
    m[2, 2] = True  # speck
    out = close_open(m, 2)
    assert out[20, 20] and not out[2, 2]
    assert np.array_equal(close_open(m, 0), m)


def test_components_area_filter_is_strict_and_capped():
    m = np.zeros((30, 60), bool)
    m[0:10, 0:10] = True  # 100 px
    m[0:10, 20:30] = True
    m[0:5, 20:40] = True  # joined: 100 + 50 = 150 px
    m[20:21, 50:55] = True  # 5 px
    assert [c.sum() for c in components(m, min_area=99)] == [100, 150]
    assert [c.sum() for c in components(m, min_area=100)] == [150]
    assert [c.sum() for c in components(m, min_area=1, max_area=120)] == [100, 5]


def test_grabcut_snaps_a_rough_box_to_the_disc():
    img, truth = disc_scene()
    rough = np.zeros_like(truth)
    rough[12:49, 62:99] = True  # box around the disc: ~40 % background
    refined = grabcut(img, rough, band=5, iterations=3)
    assert iou(rough, truth) < 0.8
    assert iou(refined, truth) > 0.9


def test_grabcut_respects_allowed_region_and_falls_back():
    img, truth = disc_scene()
    allowed = np.zeros_like(truth)
    allowed[:30] = True
    out = grabcut(img, truth & allowed, band=5, allowed=allowed)
    assert out.any() and not out[30:].any()
    whole = np.ones_like(truth)  # no background to model: GrabCut cannot run
    assert np.array_equal(grabcut(img, whole, band=5), whole)
    assert not grabcut(img, np.zeros_like(truth), band=5).any()


def test_refinement_area_filter_scales_with_image_and_refines():
    img, truth = disc_scene()  # disc area ~ 700 px; min_area 1500 at 640x320 -> ~94 px at 160x80
    rough = truth.copy()
    rough[70:75, 5:10] = True  # 25 px: below the scaled minimum
    out = Refinement()(img, rough)
    assert out.shape == (1, 80, 160) and out.dtype == bool
    assert iou(out[0], truth) > 0.9
    assert Refinement(min_area=20000)(img, rough).shape == (0, 80, 160)
    assert Refinement(max_area_fraction=0.01)(img, rough).shape == (0, 80, 160)
    assert np.array_equal(Refinement(grabcut_iterations=0, radius=0)(img, truth)[0], truth)


def test_deduplicate_drops_or_merges_near_duplicates():
    a = np.zeros((3, 20, 20), bool)
    a[0, 0:10, 0:10] = True
    a[1, 0:10, 0:9] = True  # IoU 0.9 with a[0]
    a[2, 12:20, 12:20] = True
    assert deduplicate(a, 0.8).shape == (2, 20, 20)
    assert np.array_equal(deduplicate(a, 0.8)[0], a[0])
    assert deduplicate(a, 0.95).shape == (3, 20, 20)
    assert deduplicate(np.zeros((2, 5, 5), bool)).shape == (0, 5, 5)
    b = a.copy()
    b[1, 0:10, 1:11] = True  # shifted: union grows when merged
    merged = deduplicate(b[:2], 0.5, merge=True)
    assert merged.shape == (1, 20, 20) and merged[0].sum() == 110


def test_combine_results_merges_jobs_per_image():
    m = np.zeros((1, 10, 10), bool)
    m[0, :5, :5] = True
    r1 = MaskResult({"a": m, "b": np.zeros((0, 10, 10), bool)}, pd.DataFrame({"x": [1]}))
    r2 = MaskResult({"a": m.copy()})
    masks, table = combine_results([r1, r2])
    assert masks["a"].shape == (1, 10, 10) and masks["b"].shape == (0, 10, 10)
    assert list(table["x"]) == [1]
    assert combine_results([r2])[1] is None


def test_job_images_rejects_mixed_sizes_in_one_line():
    images = {"a": np.zeros((8, 16, 3), np.uint8), "b": np.zeros((8, 12, 3), np.uint8)}
    with pytest.raises(DataError, match=r"'a' 8x16, 'b' 8x12") as err:
        job_images(MaskJob(("a",), ("b",)), images)
    assert "\n" not in str(err.value)
    with pytest.raises(DataError, match="'c'"):
        job_images(MaskJob(("a", "c")), images)
