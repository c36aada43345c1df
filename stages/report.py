"""Stage `report`: the study's statistics, tables and figures for one dataset, as Markdown and self-contained HTML.

Reads the alignment CSVs, ``scores.json`` and the mask and detector stages' metrics and galleries; the report itself
is built by ``landmarks.evaluate.report``. Writes ``layout.report``, ``layout.report_html`` (images embedded),
``layout.stats`` and the PNGs under ``layout.figures``. Every number is traceable: the report names the dataset's
size, the hash of the composed parameters and the git revision that produced it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts import Layout, require
from landmarks.artifacts.alignments import check_scores_provenance, load_alignments, load_runs
from landmarks.artifacts.atomic import atomic_dir, write_bytes_atomic, write_json_atomic, write_text_atomic
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.errors import ArtifactError
from landmarks.artifacts.rectified import Rectified
from landmarks.artifacts.timings import read_scores
from landmarks.evaluate.report import Report, ReportInputs, ReportSettings, build_report, unscored_report
from landmarks.evaluate.report_inputs import detections_reader, read_method_artifacts
from landmarks.evaluate.settings import ScoreSettings, ViewerSettings
from stages.cli import (
    all_combinations,
    git_revision,
    layout_of,
    params_hash,
    scored_combinations,
    stage_main,
    task_overrides,
)


def report_settings(cfg: DictConfig, layout: Layout) -> ReportSettings:
    names = layout.names
    simulated = cfg.dataset.loader._target_.endswith("synthetic_dataset")  # navigate runs after this report
    return ReportSettings(
        score=ScoreSettings.from_dict(OmegaConf.to_container(cfg.score, resolve=True)),
        viewer=ViewerSettings.from_dict(OmegaConf.to_container(cfg.report.viewer, resolve=True)),
        study=[c.name for c in all_combinations(cfg, extras=False)],
        baseline=f"{cfg.pipeline.baseline.method}-{cfg.pipeline.baseline.aligner}",
        params_hash=params_hash(cfg), git_revision=git_revision(),
        navigation_report=(f"{names['navigation']}/{names['report']}",
                           f"{names['navigation']}/{names['report_html']}") if simulated else None)


def write_figures(root: Path, report: Report) -> None:
    """Each figure in its place; the folder ``report.replaced`` written whole (no stale panels of earlier runs)."""
    fresh = report.replaced + "/"
    for key, data in report.figures.items():
        if not key.startswith(fresh):
            write_bytes_atomic(root / key, data)
    with atomic_dir(root / report.replaced) as out:
        for key, data in report.figures.items():
            if key.startswith(fresh):
                write_bytes_atomic(out / key[len(fresh):], data)


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    score = rect.command("stages.score")
    require(layout.scores, score, dvc=False)
    score_dicts = read_scores(layout.scores, layout.timings, score)
    check_scores_provenance(score_dicts, rect, layout.scores)
    # The failure viewer shows the pairs of the first training seed (its detections and alignments).
    viewer_layout = layout.for_seed(int(cfg.pipeline.seeds[0]))
    inputs = ReportInputs(rect, score_dicts, load_alignments(viewer_layout, scored_combinations(cfg), rect),
                          detections_reader(viewer_layout, rect), read_method_artifacts(layout, cfg.pipeline.methods),
                          layout.names["figures"], layout.names["timing_report"])
    settings = report_settings(cfg, layout)
    if rect.meta.get("has_ground_truth", True):
        runs = load_runs(layout, rect, scored_combinations(cfg), cfg.pipeline.seeds)
        if not (set(runs.estimate) | {settings.score.reference_name}) & set(score_dicts):
            raise ArtifactError(f"{layout.scores}: none of its combinations ({', '.join(score_dicts) or 'none'}) is "
                                f"aligned now ({', '.join(runs.estimate)}); re-run `{score}`")
        report = build_report(inputs, runs, settings)
    else:
        report = unscored_report(inputs, settings)
    write_figures(layout.root, report)
    write_text_atomic(layout.report, report.markdown)
    write_text_atomic(layout.report_html, report.html)
    write_text_atomic(layout.timing_report, report.timing)
    write_json_atomic(layout.stats, report.stats)
    print(f"report -> {layout.report}, {layout.report_html}: {report.message}")


main = stage_main(run)

if __name__ == "__main__":
    main()
