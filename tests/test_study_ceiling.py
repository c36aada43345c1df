"""The ceiling study (``stages.ceiling_align``, ``stages.ceiling``, ``landmarks.evaluate.studies.ceiling``): the
oracle's detections are the label images' static instances, each aligner's row is written by its own stage, and the
figures are what the alignment tables imply."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from tiny import TINY, results_overrides, run_stage_inprocess, stage_config

from landmarks.data.records import DataError
from landmarks.evaluate.studies.ceiling import oracle_detections

ALIGNER = "steered"  # SIFT's matches steered by the landmarks: fast on the tiny world
ONE_ALIGNER = f"studies.ceiling.aligners=[{ALIGNER}]"


def run_ceiling(results: Path, *extra: str, check: bool = True):
    """The study as DVC runs it: ``ceiling_align`` for its one aligner, then ``ceiling``; the two runs."""
    row = run_stage_inprocess("ceiling_align", results, ONE_ALIGNER, f"+aligner={ALIGNER}", *extra, check=check)
    return row, run_stage_inprocess("ceiling", results, ONE_ALIGNER, *extra, check=check)


# --- the oracle's detections ----------------------------------------------------------------------------------

def test_the_oracle_detections_are_the_label_images_static_instances():
    """A planted label image: a building (id 5) and a pole (id 9), a car (dynamic), sky and ground, a static speck
    below the minimum area and a static block above the maximum: the detections are the building and the pole,
    each mask the instance's pixels (at the evaluation size: half the label image's), score 1, 0 s."""
    labels = np.zeros((40, 80), np.int32)  # sky
    labels[30:] = 1  # ground
    labels[10:30, 8:24] = 5  # a building
    labels[14:30, 40:44] = 9  # a pole
    labels[20:28, 50:70] = 1003  # a parked car: dynamic
    labels[0:2, 78:80] = 7  # a static speck: 1 eval pixel of 800, under the minimum
    labels[:, 0:4] = 2  # the skyline as a wall
    big = labels.copy()
    big[:30, :] = 2  # the skyline over 75 % of the image, over the maximum; the rest ground
    fold = SimpleNamespace(index=0)
    rect = SimpleNamespace(root=Path("rectified"), folds=[fold], eval_shape=(20, 40), has_labels=lambda: True,
                           fold_eval_image_ids=lambda f: ["a", "b"], labels=lambda i: labels if i == "a" else big)
    dets = oracle_detections(rect, min_area_fraction=0.002, max_area_fraction=0.5)
    assert set(dets) == {0} and set(dets[0]) == {"a", "b"}
    a, seconds = dets[0]["a"]
    assert seconds == 0.0 and np.all(a.scores == 1.0)
    want = [labels[::2, ::2] == k for k in (2, 5, 9)]  # every instance is 2-pixel aligned: area downsampling is exact
    assert a.masks.shape == (3, 20, 40)
    assert all(np.array_equal(m, w) for m, w in zip(a.masks, want))
    np.testing.assert_array_equal(a.boxes[1], [4, 5, 12, 15])  # the building: x 8..24, y 10..30, halved
    b, _ = dets[0]["b"]
    assert len(b) == 0  # the skyline covers 75 % of it (over the maximum) and every other instance under it


def test_a_dataset_without_label_images_is_refused_in_one_line():
    rect = SimpleNamespace(root=Path("results/planetarium/rectified"), has_labels=lambda: False)
    with pytest.raises(DataError, match="no label images") as exc:
        oracle_detections(rect, min_area_fraction=0.001, max_area_fraction=0.5)
    assert "\n" not in str(exc.value) and "results/planetarium/rectified" in str(exc.value)


# --- the stage --------------------------------------------------------------------------------------------------

def plant_references(results: Path) -> dict[str, np.ndarray]:
    """Reference alignments with known errors, in the align stage's format (the current rectified identity and each
    aligner's settings): ALIKED 1 px off on every pair; SIFT 3 px off, undecided on the first pair and far off (a
    failure) on the second. Returns each one's errors in pair order."""
    rectified = results / "synthetic" / "rectified"
    pairs = pd.read_csv(rectified / "pairs.csv")
    folds = json.loads((rectified / "folds.json").read_text())
    fold_of = {pid: f["index"] for f in folds for pid in f["eval_pair_ids"]}
    pairs = pairs[pairs.pair_id.isin(fold_of)].reset_index(drop=True)
    identity = json.loads((rectified / "meta.json").read_text())["identity"]
    from stages.cli import aligner_settings_hash

    with stage_config([*TINY, *results_overrides(results)]) as cfg:
        settings = {a: aligner_settings_hash(cfg, a) for a in ("aliked", "sift")}
    off = {"aliked": np.full(len(pairs), 1.0), "sift": np.full(len(pairs), 3.0)}
    off["sift"][1] = 500.0
    for name, error in off.items():
        estimate = pairs.gt_px.to_numpy() + error
        ok = np.ones(len(pairs), bool)
        if name == "sift":
            ok[0] = False
        frame = pd.DataFrame({"pair_id": pairs.pair_id, "fold": pairs.pair_id.map(fold_of), "map_image": pairs.map_id,
                              "query_image": pairs.query_id, "gt_px": pairs.gt_px, "estimate_px": estimate,
                              "error_px": error, "ok": ok, "votes": 5, "rectified": identity,
                              "settings": settings[name]})
        out = results / "synthetic" / "alignment" / f"none-{name}.csv"
        out.parent.mkdir(parents=True, exist_ok=True)
        frame.to_csv(out, index=False)
    return {f"none-{k}": v for k, v in off.items()}


@pytest.fixture
def planted(tiny, tmp_path) -> tuple[Path, dict[str, np.ndarray]]:
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    return results, plant_references(results)


def test_the_stage_writes_the_figures_its_alignments_imply(planted):
    results, reference_errors = planted
    row, _ = run_ceiling(results)
    studies = results / "synthetic" / "studies"
    csv = studies / "ceiling" / f"world-{ALIGNER}.csv"
    assert csv.is_file() and (studies / "ceiling.md").is_file()
    assert (results / "timing" / "ceiling" / "synthetic" / "align" / f"world-{ALIGNER}.csv").is_file()
    assert not (results / "synthetic" / "timing" / "ceiling").exists()  # outside what score and report read
    assert f"world-{ALIGNER}: mean error" in row.stdout
    doc = json.loads((studies / "ceiling.json").read_text())
    assert doc["references"] == ["none-aliked", "none-sift"] and doc["rectified"]

    pairs = pd.read_csv(results / "synthetic" / "rectified" / "pairs.csv").set_index("pair_id")
    world = pd.read_csv(csv)
    assert not {"detect_s", "match_s", "seconds", "map_s"} & set(world.columns)  # the seconds live apart
    errors = {f"world-{ALIGNER}": (world.estimate_px - pairs.loc[world.pair_id, "gt_px"].to_numpy()).abs().to_numpy(),
              **reference_errors}
    threshold = doc["threshold_px"]
    assert threshold == pytest.approx(70.0 * doc["width"] / 320)
    for name, e in errors.items():
        fig = doc["combinations"][name]["all"]
        assert fig["n_pairs"] == len(e)
        assert fig["mean_error_px"] == pytest.approx(e.mean())
        assert fig["median_error_px"] == pytest.approx(np.median(e))
        assert fig["failure_rate"] == pytest.approx(np.mean(e > threshold))
        for ref in doc["references"]:
            if ref != name:
                minus = fig["minus"][ref]
                assert minus["estimate"] == pytest.approx((e - errors[ref]).mean())
                assert minus["low"] <= minus["estimate"] <= minus["high"] and minus["level"] == 0.95
        assert ({*fig["minus"]} | {name}) == {name, *doc["references"]}
    sift = doc["combinations"]["none-sift"]["all"]
    assert sift["n_undecided"] == 1 and sift["n_failures"] == 1
    # ALIKED is 1 px off everywhere, SIFT 3 px but once 500: the difference's interval is known at its ends
    assert doc["combinations"]["none-sift"]["all"]["minus"]["none-aliked"]["low"] >= 2.0 - 1e-9
    for cond in doc["conditions"]:
        assert set(doc["combinations"][f"world-{ALIGNER}"][cond]) >= {"mean_error_px", "n_places", "minus"}
    md = (studies / "ceiling.md").read_text()
    assert f"| world-{ALIGNER} " in md and "minus none-aliked" in md and "## all:" in md
    assert "_s" not in "".join(doc) and "seconds" not in json.dumps(doc)

    # the same bytes on every run
    before = {p: p.read_bytes() for p in (csv, studies / "ceiling.md", studies / "ceiling.json")}
    run_ceiling(results)
    assert {p: p.read_bytes() for p in before} == before


def test_the_figures_need_each_row_made_with_the_aligner_settings_now(planted):
    results, _ = planted
    run = run_stage_inprocess("ceiling", results, ONE_ALIGNER, check=False)
    assert run.returncode == 2 and f"world-{ALIGNER}.csv: missing" in run.error and "\n" not in run.error
    assert "python -m stages.ceiling_align" in run.error and f"+aligner={ALIGNER}" in run.error
    run_stage_inprocess("ceiling_align", results, ONE_ALIGNER, f"+aligner={ALIGNER}")
    # a row made before an edit to the aligner (another settings hash) is refused, with the command that rebuilds it
    csv = results / "synthetic" / "studies" / "ceiling" / f"world-{ALIGNER}.csv"
    row = pd.read_csv(csv)
    row["settings"] = "0123456789abcdef"
    row.to_csv(csv, index=False)
    run = run_stage_inprocess("ceiling", results, ONE_ALIGNER, check=False)
    assert run.returncode == 2 and f"world-{ALIGNER}" in run.error and "\n" not in run.error, run.error
    assert f"+aligner={ALIGNER}" in run.error


def test_a_dataset_without_label_images_is_one_line(tiny, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    shutil.rmtree(results / "synthetic" / "rectified" / "labels")
    for run in run_ceiling(results, check=False):
        assert run.returncode == 2 and "no label images" in run.error and "\n" not in run.error
    assert not (results / "synthetic" / "studies").exists()


def test_a_missing_reference_alignment_names_the_command(tiny, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    run = run_stage_inprocess("ceiling", results, ONE_ALIGNER, check=False)
    assert run.returncode == 2 and "none-aliked.csv: missing" in run.error
    assert "python -m stages.align" in run.error and "+aligner=aliked" in run.error


def test_a_row_without_its_aligner_is_one_line(tiny, tmp_path):
    run = run_stage_inprocess("ceiling_align", tmp_path / "results", ONE_ALIGNER, check=False)
    assert run.returncode == 2 and "name the aligner: +aligner=<one of studies.ceiling.aligners" in run.error
    assert f"[{ALIGNER!r}]" in run.error and "\n" not in run.error
