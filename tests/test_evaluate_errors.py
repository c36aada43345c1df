"""Per-combination error statistics against values worked out by hand on small fixed data."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from landmarks.evaluate.errors import (
    Scores,
    absolute_errors,
    area_under_cdf,
    cdf_grid,
    cdf_on_grid,
    clipped_mean_error,
    ecdf,
    errors_by_combination,
    failure_rate,
    mean_error_excluding_failures,
    scale_px,
    score,
    score_frame,
    seconds_per_pair,
    split_combination,
)

# Five errors with a tie at 1: F jumps by 1/5 at 0, 2/5 at 1, 1/5 at 3 and 1/5 at 8.
E = np.array([0.0, 1.0, 1.0, 3.0, 8.0])


def test_absolute_errors_and_validation():
    np.testing.assert_array_equal(absolute_errors([1, -2, 5], [3, 2, 5]), [2, 4, 0])
    with pytest.raises(ValueError, match="estimate has 2"):
        absolute_errors([1, 2], [1, 2, 3])
    with pytest.raises(ValueError, match="finite"):
        absolute_errors([np.nan], [0.0])


def test_scale_px_and_split_combination():
    assert scale_px(70, width=320, reference_width=320) == 70
    assert scale_px(70, width=640, reference_width=320) == 140
    assert scale_px(10, width=100, reference_width=50) == 20
    assert scale_px(70) == 70  # no widths: the length as it is
    with pytest.raises(ValueError, match="both"):
        scale_px(70, width=640)  # a width without the reference it scales from
    assert split_combination("autodidact32-template") == ("autodidact32", "template")
    assert split_combination("none-sift") == ("none", "sift")
    assert split_combination("m-two-part") == ("m", "two-part")  # the first hyphen splits
    with pytest.raises(ValueError):
        split_combination("nohyphen")


def test_ecdf_by_hand_is_right_continuous():
    t = [-1, 0, 0.5, 1, 2.9, 3, 7.99, 8, 100]
    np.testing.assert_array_equal(ecdf(E, t), [0, 0.2, 0.2, 0.6, 0.6, 0.8, 0.8, 1, 1])
    assert ecdf(E, 1.0) == 0.6 and isinstance(ecdf(E, 1.0), float)
    assert math.isnan(ecdf([], 1.0))


def test_cdf_on_grid_by_hand_and_scaled():
    t, f = cdf_on_grid(E, max_t_px=8, step_px=2)
    np.testing.assert_array_equal(t, [0, 2, 4, 6, 8])
    np.testing.assert_array_equal(f, [0.2, 0.6, 0.8, 0.8, 1.0])
    # At twice the reference width the grid covers twice the pixels: 0, 4, 8.
    t, f = cdf_on_grid(E, max_t_px=4, step_px=2, width=640, reference_width=320)
    np.testing.assert_array_equal(t, [0, 4, 8])
    np.testing.assert_array_equal(f, [0.2, 0.8, 1.0])
    assert cdf_grid(1.0, 0.1).size == 11  # the end point survives floating-point division


def test_failure_rate_by_hand():
    assert failure_rate(E, 3) == pytest.approx(1 / 5)  # e == T is not a failure
    assert failure_rate(E, 2) == pytest.approx(2 / 5)
    assert failure_rate(E, 2, width=640, reference_width=320) == pytest.approx(1 / 5)  # T = 4 px at 640 wide
    assert failure_rate(E, 70.0) == 0.0  # the study's 70 px
    assert math.isnan(failure_rate([], 70.0))


def test_area_under_cdf_by_hand_and_by_integration():
    # T = 4: min(e, 4) = 0, 1, 1, 3, 4, mean 1.8, so AUC = 1 - 1.8 / 4 = 0.55. By hand from the steps:
    # F = 0.2 on [0, 1), 0.6 on [1, 3), 0.8 on [3, 4): (0.2 + 1.2 + 0.8) / 4 = 0.55.
    assert clipped_mean_error(E, 4) == pytest.approx(1.8)
    assert area_under_cdf(E, 4) == pytest.approx(0.55)
    # Independent check: midpoint rule on the step function, exact here because every jump is on the grid.
    n = 40_000
    mids = (np.arange(n) + 0.5) * (4 / n)
    assert area_under_cdf(E, 4) == pytest.approx(np.mean(ecdf(E, mids)), abs=1e-9)
    assert area_under_cdf([0, 0], 4) == 1.0
    assert area_under_cdf([9, 9], 4) == 0.0


def test_mean_error_excluding_failures():
    assert mean_error_excluding_failures(E, 4) == pytest.approx(1.25)  # mean of 0, 1, 1, 3
    assert math.isnan(mean_error_excluding_failures([100.0], 4))


def test_seconds_per_pair():
    t = seconds_per_pair([0.1, 0.3], [0.2, 0.2])
    assert t == pytest.approx({"detection_s": 0.2, "matching_s": 0.2, "total_s": 0.4, "fps": 2.5})
    t = seconds_per_pair(None, [0.5, 0.5])  # SIFT: no network
    assert t["detection_s"] == 0 and t["fps"] == pytest.approx(2.0)
    assert all(math.isnan(v) for v in seconds_per_pair().values())
    assert seconds_per_pair([0.0], [0.0])["fps"] == math.inf
    with pytest.raises(ValueError):
        seconds_per_pair([0.1], [0.1, 0.2])


def test_score_fields_and_json_round_trip():
    timing = dict(detection_s=[0.1] * 5, matching_s=[0.3] * 5)
    s = score([0, 1, 1, 3, 108], [0] * 5, combination="autodidact32-template", ok=[1, 1, 0, 1, 0], threshold_px=70.0, **timing)
    assert (s.method, s.aligner, s.n_pairs, s.n_undecided, s.n_failures) == ("autodidact32", "template", 5, 2, 1)
    assert s.mean_error_px == pytest.approx(113 / 5)
    assert s.median_error_px == 1.0
    assert (s.f_at_threshold, s.failure_rate) == pytest.approx((0.8, 0.2))
    assert s.auc_at_threshold == pytest.approx(1 - (5 + 70) / 5 / 70)
    assert s.mean_error_ok_px == pytest.approx(5 / 4)
    assert (s.total_s, s.fps) == pytest.approx((0.4, 2.5))
    d = s.to_dict()
    assert set(d) == {f for f in Scores.__dataclass_fields__}
    json.dumps(d, allow_nan=False)
    assert Scores.from_dict(json.loads(json.dumps(d))) == s


def test_score_without_pairs_serialises_nan_as_none():
    s = score([], [], combination="none-sift", threshold_px=70.0)
    d = s.to_dict()
    assert d["n_pairs"] == 0 and d["mean_error_px"] is None and d["fps"] is None
    json.dumps(d, allow_nan=False)
    back = Scores.from_dict(d)
    assert math.isnan(back.mean_error_px) and math.isnan(back.fps)
    # fps = inf (zero time) also serialises as None and comes back as inf.
    z = score([1.0], [1.0], combination="a-b", detection_s=[0.0], matching_s=[0.0], threshold_px=70.0)
    assert z.to_dict()["fps"] is None and Scores.from_dict(z.to_dict()).fps == math.inf


def test_score_threshold_scales_with_width():
    s = score([100.0, 0.0], [0.0, 0.0], combination="a-b", threshold_px=70.0, width=640, reference_width=320)  # T = 140 px at 640 wide
    assert s.threshold_px == 140 and s.failure_rate == 0.0
    assert score([100.0, 0.0], [0.0, 0.0], combination="a-b", threshold_px=70.0).failure_rate == 0.5


def test_frames_are_grouped_by_combination_in_order():
    df = pd.DataFrame(
        {
            "method": ["m", "none", "m"],
            "aligner": ["a", "sift", "a"],
            "estimate": [1.0, 5.0, 3.0],
            "gt": [0.0, 0.0, 0.0],
            "ok": [True, False, True],
        }
    )
    scores = score_frame(df, threshold_px=70.0)
    assert list(scores) == ["m-a", "none-sift"]
    assert scores["m-a"].mean_error_px == 2.0 and scores["none-sift"].n_undecided == 1
    errs = errors_by_combination(df)
    np.testing.assert_array_equal(errs["m-a"], [1.0, 3.0])
    long = pd.DataFrame({"combination": ["x-y", "x-y"], "error": [2.0, 4.0]})
    np.testing.assert_array_equal(errors_by_combination(long)["x-y"], [2.0, 4.0])
    with pytest.raises(ValueError, match="non-negative"):
        errors_by_combination({"x-y": [-1.0]})
