"""Tables 1-3, the full and cross-dataset tables, and the markdown renderer."""

import math

import numpy as np
import pandas as pd
import pytest

from landmarks.evaluate.errors import score
from landmarks.evaluate.stats import meaningfulness_tests
from landmarks.evaluate.tables import (
    cross_dataset_table,
    error_table,
    meaningfulness_table,
    scores_table,
    timing_table,
    to_markdown,
)

GT = np.zeros(4)


@pytest.fixture
def scores():
    return {
        "m-a": score([1, 2, 3, 100], GT, combination="m-a", detection_s=[0.2] * 4, matching_s=[0.05] * 4, threshold_px=70.0),
        "m-b": score([5, 5, 5, 5], GT, combination="m-b", detection_s=[0.2] * 4, matching_s=[0.3] * 4, threshold_px=70.0),
        "none-sift": score([0, 1, 1, 2], GT, combination="none-sift", matching_s=[0.5] * 4, threshold_px=70.0),
        "n-x": score([], [], combination="n-x", threshold_px=70.0),
    }


def test_scores_table_has_every_field(scores):
    df = scores_table(scores)
    assert list(df.index) == list(scores) and df.index.name == "combination"
    assert df.loc["m-a", "n_failures"] == 1 and math.isnan(df.loc["n-x", "mean_error_px"])


def test_error_table_sorted_ascending_nan_last(scores):
    df = error_table(scores, ["m-a", "n-x", "none-sift", "m-b"])
    assert list(df.index) == ["none-sift", "m-b", "m-a", "n-x"]
    assert list(df.columns) == ["mean error [px]", "median error [px]", "failure rate", "pairs"]
    assert df.loc["m-a"].tolist() == pytest.approx([26.5, 2.5, 0.25, 4])
    with pytest.raises(KeyError):
        error_table(scores, ["q-q"])


def test_timing_table_separates_detection_and_matching(scores):
    df = timing_table(scores, ["m-a", "none-sift"])
    assert list(df.index) == ["m-a", "none-sift"]
    assert df.loc["m-a"].tolist() == pytest.approx([0.2, 0.05, 0.25, 4.0])
    assert df.loc["none-sift"].tolist() == pytest.approx([0.0, 0.5, 0.5, 2.0])


def test_meaningfulness_table():
    g = np.linspace(-50, 50, 9)
    res = meaningfulness_tests({"m-a": (2 * g + np.sin(g), g), "m-b": (np.zeros(9), g)}, threshold_px=70.0)
    df = meaningfulness_table(res)
    assert list(df.index) == ["m-a", "m-b"]
    assert df["meaningful"].tolist() == [True, False]
    assert df.loc["m-a", "alpha_S"] == pytest.approx(1 - 0.95**0.5)
    assert df.loc["m-b", "note"].startswith("constant estimate")
    assert "R2" in df.columns and "p" in df.columns


def test_cross_dataset_table(scores):
    other = [score([3, 3], [0, 0], combination="m-a", threshold_px=70.0), score([1, 1], [0, 0], combination="z-z", threshold_px=70.0)]
    df = cross_dataset_table({"d1": scores, "d2": other})
    assert list(df.index) == ["m-a", "m-b", "none-sift", "n-x", "z-z"]
    assert list(df.columns) == [(d, m) for d in ("d1", "d2") for m in ("mean_error_px", "failure_rate")]
    assert df.loc["m-a", ("d2", "mean_error_px")] == 3.0
    assert math.isnan(df.loc["z-z", ("d1", "failure_rate")])
    with pytest.raises(ValueError):
        cross_dataset_table({"d1": scores}, metrics=["nope"])


def test_to_markdown_exact():
    df = pd.DataFrame(
        {"name": ["a|b", "c"], "x": [1.23456, math.nan], "ok": [True, False], "n": [3, 10]},
        index=pd.Index(["r1", "r2"], name="row"),
    )
    assert to_markdown(df) == (
        "| row | name |     x | ok  |   n |\n"
        "| --- | ---- | ----: | --- | --: |\n"
        "| r1  | a\\|b | 1.235 | yes |   3 |\n"
        "| r2  | c    |   n/a | no  |  10 |\n"
    )


def test_to_markdown_options_and_multiindex(scores):
    md = to_markdown(cross_dataset_table({"d1": scores}), floatfmt=".2f", index=False)
    first = md.splitlines()[0]
    assert first.startswith("| d1 / mean_error_px") and "combination" not in first
    assert "26.50" in md
    assert len(md.splitlines()) == 2 + len(scores)


def test_condition_table_splits_errors_by_pair_condition():
    from landmarks.evaluate.tables import condition_table

    errors = {"a": np.array([[1.0, 2.0, 100.0, 4.0]]), "b": np.array([1.0, 1.0, 1.0, 1.0])}
    cond = ["night-night", "night-night", "night-day", "night-day"]
    t = condition_table(errors, cond, ["a", "b"], threshold_px=70.0)
    assert t.loc[("a", "night-night"), "mean_error_px"] == 1.5
    assert t.loc[("a", "night-day"), "failure_rate"] == 0.5 and t.loc[("a", "night-night"), "failure_rate"] == 0.0
    assert t.loc[("a", "all"), "n_pairs"] == 4 and t.loc[("b", "night-day"), "median_error_px"] == 1.0
