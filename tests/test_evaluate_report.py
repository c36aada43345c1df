"""The score, report and summary chains of ``landmarks.evaluate`` in-process: settings from conf/, the scores of a
dataset with and without ground truth, the mask sections, the failure viewer, the unscored report and the
cross-dataset summary. (tests/test_seeds.py runs the stages themselves on two seeds.)"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from conftest import PROJECT_ROOT
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from landmarks.evaluate.mask_sections import MethodArtifacts, mask_sections, stage_timing_sections
from landmarks.evaluate.report import ReportInputs, ReportSettings, scored_runs, unscored_report
from landmarks.evaluate.scoring import score_dataset, unscored_dataset
from landmarks.evaluate.settings import ScoreSettings, ViewerSettings
from landmarks.evaluate.summary import cross_dataset_summary
from landmarks.evaluate.viewer_sections import failure_sections
from landmarks.types.runs import Runs


@pytest.fixture(scope="module")
def cfg():
    with initialize_config_dir(config_dir=str(PROJECT_ROOT / "conf"), version_base="1.3"):
        return compose(config_name="config")


@pytest.fixture(scope="module")
def settings(cfg) -> ScoreSettings:
    return ScoreSettings.from_dict(OmegaConf.to_container(cfg.score, resolve=True))


def test_settings_are_conf_values(cfg, settings):
    s = cfg.score
    assert (settings.failure_px, settings.reference_width, settings.alpha) == (s.failure_px, s.reference_width, s.alpha)
    assert (settings.reference_name, settings.reference_shift_px) == (s.reference.name, s.reference.shift_px)
    assert settings.permutations == s.permutations and settings.tie_tolerance == s.tie_tolerance
    assert settings.bootstrap == dict(n_resamples=s.bootstrap.resamples, seed=s.bootstrap.seed, level=s.bootstrap.level)
    assert settings.scaling(160) == dict(threshold_px=s.failure_px, width=160, reference_width=s.reference_width)
    assert settings.threshold_at(160) == pytest.approx(s.failure_px * 160 / s.reference_width)
    grid = settings.cdf_grid(160)
    assert grid[0] == 0 and grid[-1] == pytest.approx(s.cdf_max_px * 160 / s.reference_width)
    viewer = ViewerSettings.from_dict(OmegaConf.to_container(cfg.report.viewer))
    assert (viewer.largest, viewer.typical, viewer.seed) == (cfg.report.viewer.largest, cfg.report.viewer.typical,
                                                              cfg.report.viewer.seed)


def _runs(n_places=8, per_place=3, seed=0) -> Runs:
    rng = np.random.default_rng(seed)
    n = n_places * per_place
    gt = rng.normal(0, 20, n)
    est = {"none-sift": gt[None] + rng.normal(0, 3, (1, n)), "optflow-template": gt[None] + rng.normal(0, 30, (1, n))}
    ok = {k: np.ones_like(v, dtype=bool) for k, v in est.items()}
    ok["optflow-template"][0, :4] = False
    seconds = {k: {"detect_s": np.full((1, n), 0.1), "match_s": np.full((1, n), 0.02),
                   "seconds": np.full((1, n), 0.12)} for k in est}
    return Runs([0], gt, np.repeat(np.arange(n_places), per_place), est, ok, seconds)


def test_score_dataset_adds_the_reference_and_records_the_rectified_identity(settings):
    fast = ScoreSettings(**{**settings.__dict__, "bootstrap_resamples": 200})
    result = score_dataset(_runs(), fast, width=160.0, rectified="abc")
    assert list(result.scores) == ["none-sift", "optflow-template", fast.reference_name]
    for d in result.scores.values():
        assert d["rectified"] == "abc" and d["mean_error_fraction"] == pytest.approx(d["mean_error_px"] / 160.0)
    assert result.scores["optflow-template"]["n_undecided"] == 4
    assert set(result.cdf["combination"]) == set(result.scores) and {"cdf_low", "cdf_high"} <= set(result.cdf)
    assert len(result.lines) == 3 and result.lines[0].startswith("none-sift")


def test_unscored_dataset_counts_and_timings_only(settings):
    result = unscored_dataset(_runs(), settings, width=160.0, rectified="abc", dataset="bags")
    assert list(result.scores) == ["none-sift", "optflow-template"]  # no reference: nothing to compare it with
    for d in result.scores.values():
        assert d["ground_truth"] is False and d["rectified"] == "abc" and d["n_failures"] == 0
        assert d["mean_error_fraction"] is None and d["mean_error_px"] is None  # NaN as JSON null
        assert d["total_s"] == pytest.approx(0.12)
    assert result.cdf.empty and list(result.cdf.columns) == ["combination", "error_px", "cdf"]
    assert result.lines[-1] == "no ground truth was given for bags: the pairs were aligned, not scored"


def test_scored_runs_keep_the_scored_combinations_and_the_reference(settings):
    runs = scored_runs(_runs(), settings, {"none-sift": {}, settings.reference_name: {}})
    assert list(runs.estimate) == ["none-sift", settings.reference_name]
    assert (runs.estimate[settings.reference_name] == settings.reference_shift_px).all()
    with pytest.raises(ValueError, match="no alignment results"):  # an ArtifactError is a DataError (ValueError)
        scored_runs(_runs(), settings, {"other-aligner": {}})


def _mask_metrics(precision=None):
    return {"n_images": 10, "masks_per_image": 3.5, "seconds_per_image": 0.2,
            "area_fraction": {"median": 0.1, "p90": 0.3}, "area_fraction_over_third": 0.05, "precision": precision,
            "recall": None if precision is None else 0.4, "dynamic_fraction": None if precision is None else 0.01}


def test_mask_sections_show_what_exists():
    assert mask_sections([MethodArtifacts("optflow"), MethodArtifacts("temporal")], {}) == []
    figures = {}
    training = {"fold0": {"n_train": 8, "n_val": 2, "epochs": 1, "seconds_per_epoch": 3.0,
                          "final": {"bbox_map": 0.5, "segm_map": 0.4, "bbox_map_50": 0.7, "segm_map_50": 0.6}}}
    artifacts = [MethodArtifacts("optflow", masks=_mask_metrics(), training=training,
                                 mask_gallery=("masks/optflow/gallery.png", b"m"),
                                 detection_gallery=("seeds/0/detections/optflow/gallery.png", b"d")),
                 MethodArtifacts("temporal", mask_gallery=("masks/temporal/gallery.png", b"t"))]
    md = "\n".join(mask_sections(artifacts, figures))
    # a gallery without its metrics is not shown; without ground-truth labels the quality columns are left out
    assert figures == {"masks/optflow/gallery.png": b"m", "seeds/0/detections/optflow/gallery.png": b"d"}
    assert "## Generated masks" in md and "precision (static)" not in md and "temporal" not in md
    assert "![masks optflow](masks/optflow/gallery.png)" in md
    assert "## Detector training" in md and "fold0" in md and "s/epoch" not in md and "| s/image" not in md
    assert "## Detections on map | query pairs" in md
    assert "![detections optflow](seeds/0/detections/optflow/gallery.png)" in md
    timed = [MethodArtifacts("optflow", masks_timing={"seconds_per_image": 0.2},
                             training_timing={"fold0": {"seconds_per_epoch": 3.0}}), MethodArtifacts("temporal")]
    timing_md = "\n".join(stage_timing_sections(timed))
    assert "masks: s/image" in timing_md and "train fold0: s/epoch" in timing_md and "temporal" not in timing_md
    assert stage_timing_sections([MethodArtifacts("temporal")]) == []
    with_quality = "\n".join(mask_sections([MethodArtifacts("optflow", masks=_mask_metrics(0.9))], {}))
    assert "precision (static)" in with_quality and "on dynamic" in with_quality


def _rect(n=12, has_ground_truth=True):
    rng = np.random.default_rng(0)
    pairs = [SimpleNamespace(pair_id=i, gt_px=float(rng.normal(0, 10))) for i in range(n)]
    images = {f"i{k}": rng.integers(0, 255, (32, 64, 3), dtype=np.uint8) for k in range(2 * n)}
    meta = {"dataset": "bags", "eval_width": 64, "n_images": 2 * n, "n_places": n, "n_traversals": 2,
            "n_eval_pairs": n, "has_ground_truth": has_ground_truth}
    return SimpleNamespace(meta=meta, pairs=pairs, eval_pairs=pairs, eval_image=images.__getitem__)


def _frame(rect, offset):
    n = len(rect.pairs)
    return pd.DataFrame({"pair_id": np.arange(n), "fold": 0, "map_image": [f"i{k}" for k in range(n)],
                         "query_image": [f"i{n + k}" for k in range(n)], "gt_px": np.nan,
                         "estimate_px": [p.gt_px + offset * (k % 3) for k, p in enumerate(rect.pairs)]})


def test_failure_sections_one_panel_per_kind_under_the_figures_folder():
    rect, figures = _rect(), {}
    lines = failure_sections(rect, {"none-sift": _frame(rect, 5.0)}, ["none-sift"], ViewerSettings(2, 3, 0),
                             lambda method: None, "figs", figures)
    assert sorted(figures) == ["figs/failures/none-sift-largest.png", "figs/failures/none-sift-typical.png"]
    assert all(v.startswith(b"\x89PNG") for v in figures.values())
    md = "\n".join(lines)
    assert md.startswith("## Failure viewer") and "the 2 pairs with the largest errors and 3 typical" in md
    assert "![none-sift largest errors](figs/failures/none-sift-largest.png)" in md


def test_unscored_report_shows_the_baseline_and_each_methods_most_decided_combination(settings):
    rect = _rect(has_ground_truth=False)
    scores = {}
    for name, undecided in (("none-sift", 0), ("optflow-template", 5), ("optflow-conv", 2)):
        method, aligner = name.split("-")
        scores[name] = {"combination": name, "method": method, "aligner": aligner, "width": 64.0,
                        "threshold_px": 14.0, "n_pairs": 12, "n_undecided": undecided, "n_failures": 0,
                        "mean_error_px": None, "median_error_px": None, "f_at_threshold": None,
                        "failure_rate": None, "auc_at_threshold": None, "mean_error_ok_px": None,
                        "detection_s": 0.1, "matching_s": 0.02, "total_s": 0.12, "fps": 1 / 0.12,
                        "ground_truth": False}
    frames = {k: _frame(rect, 3.0) for k in scores} | {"temporal-conv": _frame(rect, 1.0)}  # not scored: not shown
    inputs = ReportInputs(rect, scores, frames, lambda method: None, [], "figures", "timing.md")
    report = unscored_report(inputs, ReportSettings(settings, ViewerSettings(4, 4, 0), study=[], baseline="none-sift",
                                                    params_hash="x", git_revision="y"))
    assert report.stats == {"ground_truth": False, "representatives": []}
    assert "no ground truth was given" in report.markdown and "Table 1" not in report.markdown
    assert "### none-sift" in report.markdown and "### optflow-conv" in report.markdown
    assert "### optflow-template" not in report.markdown and "temporal-conv" not in report.markdown
    assert report.replaced == "figures" and all(k.startswith("figures/failures/") for k in report.figures)
    assert "figures/failures/optflow-conv-typical.png" in report.figures
    assert report.html.count("data:image/png;base64,") == len(report.figures)
    assert "8.33" in report.timing and "ms/pair" not in report.markdown  # the seconds in timing.md only


def test_cross_dataset_summary_leaves_out_datasets_without_ground_truth(settings):
    scored = score_dataset(_runs(), ScoreSettings(**{**settings.__dict__, "bootstrap_resamples": 100}),
                           width=160.0, rectified=None).scores
    unscored = unscored_dataset(_runs(), settings, width=160.0, rectified=None, dataset="bags").scores
    assert cross_dataset_summary({}, failure_px=70.0, reference_width=320) is None
    assert cross_dataset_summary({"bags": unscored}, failure_px=70.0, reference_width=320) is None
    md = cross_dataset_summary({"synthetic": scored, "bags": unscored}, failure_px=70.0, reference_width=320)
    assert md.startswith("# Cross-dataset summary") and "at 320 px wide" in md and "(error > 70 px)" in md
    assert "synthetic" in md and "bags" not in md and "optflow-template" in md


def test_the_header_names_the_detectors_precision_and_kernels():
    """Every fold's recorded precision and kernels, one phrase per distinct pair (methods named when they differ)."""
    from landmarks.evaluate.report import detectors_line

    fp32 = {"precision": "float32", "kernels": "CPU AVX2, bfloat16 emulated"}
    same = [MethodArtifacts("optflow", training={"fold0": fp32}),
            MethodArtifacts("temporal", training={"fold0": fp32, "fold1": fp32})]
    assert detectors_line(same) == "- detectors trained in float32 on CPU AVX2, bfloat16 emulated"
    mixed = [*same, MethodArtifacts("autodidact32", training={"fold0": {"precision": "bfloat16"}})]
    assert detectors_line(mixed) == ("- detectors trained in float32 on CPU AVX2, bfloat16 emulated (optflow, "
                                     "temporal); bfloat16 on kernels not recorded (autodidact32)")
    assert detectors_line([MethodArtifacts("optflow")]) == "- detectors: no training metrics"


def test_the_kernels_say_whether_bfloat16_is_native():
    import torch

    from landmarks.detect.precision import compute_kernels, native_bfloat16

    words = compute_kernels("cpu")
    assert words.startswith(f"CPU {torch.backends.cpu.get_cpu_capability()}, bfloat16 ")
    assert ("native" in words) == native_bfloat16(torch.device("cpu"))
