"""The report stage in one call: the study's statistics, tables and figures of one dataset as Markdown, HTML (images
embedded), ``stats.json`` and PNGs.

:func:`build_report` runs the study's chain on the scored runs (the no-information reference, representatives,
Table 1, the paired tests, the verdict: :func:`~landmarks.evaluate.analysis.analyse`) and assembles the report from
:mod:`~landmarks.evaluate.tables`, :mod:`~landmarks.evaluate.figures`, the mask sections and the failure viewer.
:func:`unscored_report` is the report of a dataset without ground truth. Nothing here reads or writes a file.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from landmarks.artifacts.errors import ArtifactError
from landmarks.evaluate.analysis import Analysis, analyse, cdf_bands
from landmarks.evaluate.errors import Scores
from landmarks.evaluate.figures import figure_png, plot_cdf_grid, plot_error_by_hour, plot_error_distribution
from landmarks.evaluate.html import markdown_to_html
from landmarks.evaluate.mask_sections import MethodArtifacts, mask_sections, stage_timing_sections
from landmarks.evaluate.settings import ScoreSettings, ViewerSettings
from landmarks.evaluate.tables import (
    condition_table,
    scores_table,
    statistics_markdown,
    timing_markdown,
    to_markdown,
    verdict_markdown,
)
from landmarks.evaluate.viewer_sections import FAILURES, DetectionsOf, failure_sections
from landmarks.types.runs import Runs

if TYPE_CHECKING:
    from landmarks.artifacts.rectified import Rectified


@dataclass(frozen=True)
class ReportSettings:
    """Plain values the report needs besides the data.

    ``study`` lists the combinations representatives are picked from, in the pipeline's order (exact ties go to the
    first; extra aligners are scored but not ranked); ``navigation_report`` the paths (Markdown, HTML, relative to
    the dataset folder) of the navigate stage's report when navigate runs after this report (a simulated world),
    else None.
    """

    score: ScoreSettings
    viewer: ViewerSettings
    study: list[str]
    baseline: str
    params_hash: str
    git_revision: str
    navigation_report: tuple[str, str] | None = None


@dataclass(frozen=True)
class ReportInputs:
    """The data of one dataset: the rectified artifact (``rect``: meta, pairs, images), ``scores.json`` as read,
    the viewer seed's alignment frames, its detections, the mask methods' artifacts, the figures folder's name
    (``pipeline.layout.figures``) and the timing file's (``pipeline.layout.timing_report``, which the report links)."""

    rect: Rectified
    score_dicts: Mapping[str, Mapping]
    frames: Mapping[str, pd.DataFrame]
    detections_of: DetectionsOf
    methods: list[MethodArtifacts]
    figures_dir: str
    timing_file: str


@dataclass(frozen=True)
class Report:
    """What the report stage writes: ``markdown``, ``html``, ``stats`` (``stats.json``), ``figures`` (PNG bytes by
    path under the dataset folder) and ``timing`` (``timing.md``: the seconds, apart so that the rest reproduces
    byte for byte). Every figure under ``replaced`` belongs to this report: that folder is written whole, so no stale
    panel of an earlier report survives. ``message`` is the stage's last line."""

    markdown: str
    html: str
    stats: dict
    figures: dict[str, bytes]
    replaced: str
    message: str
    timing: str


def scored_runs(runs: Runs, settings: ScoreSettings, scored) -> Runs:
    """``runs`` with the no-information reference added, restricted to the combinations in ``scored`` (the keys of
    ``scores.json``), as the report analyses them."""
    runs = runs.with_constant(settings.reference_name, settings.reference_shift_px)
    runs = dataclasses.replace(runs, estimate={k: v for k, v in runs.estimate.items() if k in scored})
    if not runs.estimate:
        raise ArtifactError("no alignment results for the combinations of scores.json; re-run score")
    return runs


def analyse_study(runs: Runs, settings: ScoreSettings, *, study: list[str], baseline: str, width: float) -> Analysis:
    """:func:`~landmarks.evaluate.analysis.analyse` with the settings of ``conf/score.yaml`` on :func:`scored_runs`;
    the report and the notebook both call this."""
    return analyse(runs, study=study, baseline=baseline, reference=settings.reference_name,
                   tie_tolerance=settings.tie_tolerance, alpha=settings.alpha, n_permutations=settings.permutations,
                   **settings.bootstrap, **settings.scaling(width))


def _scored_frames(inputs: ReportInputs) -> dict[str, pd.DataFrame]:
    return {k: f for k, f in inputs.frames.items() if k in inputs.score_dicts}


def detectors_line(methods) -> str:
    """How the detectors were computed, from their models' metrics (every fold of every method): the precision
    and the kernels (``landmarks.detect.precision.compute_kernels``) recorded at training. Seed 0 on another CPU
    gives other detectors: this line says which ones a report's figures come from."""
    found = {}
    for m in methods:
        for fold in (m.training or {}).values():
            if isinstance(fold, dict) and "precision" in fold:
                key = (fold["precision"], fold.get("kernels", "kernels not recorded"))
                found.setdefault(key, []).append(m.method)
    if not found:
        return "- detectors: no training metrics"
    parts = [f"{precision} on {kernels}" + (f" ({', '.join(dict.fromkeys(names))})" if len(found) > 1 else "")
             for (precision, kernels), names in found.items()]
    return f"- detectors trained in {'; '.join(parts)}"


def _dataset_line(meta: Mapping, width: float) -> str:
    return (f"- dataset: {meta['n_images']} images ({meta['n_places']} places x {meta['n_traversals']} traversals), "
            f"{meta['n_eval_pairs']} evaluation pairs in {meta['n_folds']} fold(s), evaluated at {int(width)} px wide")


def _condition_sections(rect: Rectified, runs: Runs, reps: list[str], baseline: str, s: ScoreSettings, width: float,
                        figures_dir: str, figures: dict) -> list[str]:
    """The "By condition" section (pairs labelled by rectify: "<map>-<query>" conditions): errors and failure
    rates per condition of the representatives and every baseline, a CDF grid per condition, and the error against
    the query's hour per representative. Adds its figures to ``figures``; [] without labels."""
    if runs.conditions is None:
        return []
    scaling = s.scaling(width)
    cond = np.asarray(runs.conditions).astype(str)
    # every baseline too (the combinations of the baseline's method: SIFT and each learned local feature), so that
    # each is compared condition by condition with the strongest
    method = baseline.split("-", 1)[0]
    baselines = [k for k in runs.estimate if k.split("-", 1)[0] == method and k != s.reference_name]
    shown = [k for k in dict.fromkeys(reps + [baseline] + baselines) if k in runs.estimate]
    lines = ["## By condition", "",
             "Pairs labelled by the conditions of their map and query (`<map>-<query>`; day / twilight / night by the "
             "sun's elevation, seasons on the real sets); representatives and the baseline:", "",
             to_markdown(condition_table({k: runs.errors(k) for k in shown}, cond, shown, s.threshold_at(width))), ""]
    for label in dict.fromkeys(cond.tolist()):
        name = f"{figures_dir}/cdf_grid_{''.join(c if c.isalnum() or c in '-_' else '_' for c in label)}.png"
        sub = {k: runs.errors(k)[:, cond == label].ravel() for k in runs.estimate}
        figures[name] = figure_png(plot_cdf_grid(sub, representatives=reps, baseline=baseline,
                                                 references=[s.reference_name],
                                                 title=f"{rect.meta['dataset']}: error CDFs, {label}",
                                                 max_t_px=s.cdf_max_px, **scaling))
        lines += [f"![error CDFs {label}]({name})", ""]
    hours = np.array([rect.record_by_id[p.query_id].time / 3600.0 % 24.0 for p in rect.eval_pairs])
    figures[f"{figures_dir}/error_by_hour.png"] = figure_png(
        plot_error_by_hour({k: runs.errors(k) for k in shown}, hours, conditions=cond, **scaling))
    lines += [f"![error against the query's hour]({figures_dir}/error_by_hour.png)", ""]
    return lines


def build_report(inputs: ReportInputs, runs: Runs, settings: ReportSettings) -> Report:
    """The report of a scored dataset from every seed's ``runs`` (combinations without scores are left out)."""
    rect, s, fig_dir = inputs.rect, settings.score, inputs.figures_dir
    scores = {k: Scores.from_dict(v) for k, v in inputs.score_dicts.items()}
    runs = scored_runs(runs, s, scores)
    meta, width, baseline = rect.meta, float(rect.meta["eval_width"]), settings.baseline
    scaling = s.scaling(width)
    errors = {k: runs.errors(k).ravel() for k in runs.estimate}
    analysis = analyse_study(runs, s, study=settings.study, baseline=baseline, width=width)
    reps = analysis.representatives
    band = cdf_bands(dataclasses.replace(runs, estimate={k: runs.estimate[k] for k in reps + [s.reference_name]}),
                     s.cdf_grid(width), **s.bootstrap)
    bands = {k: (g["error_px"].to_numpy(), g["cdf_low"].to_numpy(), g["cdf_high"].to_numpy())
             for k, g in band.groupby("combination", sort=False)}

    figures = {}
    figures[f"{fig_dir}/cdf_grid.png"] = figure_png(plot_cdf_grid(
        errors, representatives=reps, baseline=baseline, references=[s.reference_name], bands=bands,
        title=f"{meta['dataset']}: error CDFs", max_t_px=s.cdf_max_px, **scaling))
    figures[f"{fig_dir}/errors_representatives.png"] = figure_png(
        plot_error_distribution({k: errors[k] for k in reps}, title="absolute error per representative", **scaling))
    by_condition = _condition_sections(rect, runs, reps, baseline, s, width, fig_dir, figures)
    lines = [
        f"# Alignment report: {meta['dataset']}",
        "",
        _dataset_line(meta, width),
        f"- failure threshold: {s.failure_px:g} px at {s.reference_width} px wide ({s.threshold_at(width):g} px here)",
        f"- parameters hash: {settings.params_hash}; git revision: {settings.git_revision}",
        detectors_line(inputs.methods),
        f"- training seeds: {', '.join(str(k) for k in analysis.seeds)} (`pipeline.seeds`); statistical units: "
        "places (a pair's place is its map image's place)",
        "",
        verdict_markdown(analysis),
        "",
        "## Error CDFs",
        "",
        f"Bands: {100 * s.bootstrap_level:g} % pointwise bootstrap intervals (places resampled), representatives "
        f"panel; dotted grey: the no-information reference ({s.reference_name}, shift {s.reference_shift_px:g} px).",
        "",
        f"![error CDFs]({fig_dir}/cdf_grid.png)",
        "",
        *statistics_markdown(analysis, scores),
        f"Seconds (Table 3, every combination's per pair, mask generation, training): "
        f"[{inputs.timing_file}]({inputs.timing_file}), a file of its own (they differ on every run, so they stay "
        "out of this one).",
        "",
        *by_condition,
        f"![errors per representative]({fig_dir}/errors_representatives.png)",
        "",
        "## All combinations",
        "",
        to_markdown(scores_table(scores)[["n_pairs", "n_undecided", "mean_error_px", "median_error_px", "failure_rate",
                                          "auc_at_threshold"]]),
        "",
    ]
    embedded = dict(figures)  # the galleries are the mask and infer stages' files: embedded, not rewritten
    lines += mask_sections(inputs.methods, embedded)
    viewer: dict[str, bytes] = {}
    frames = _scored_frames(inputs)
    lines += failure_sections(rect, frames, [k for k in reps if k in frames], settings.viewer, inputs.detections_of,
                              fig_dir, viewer)
    figures.update(viewer)
    embedded.update(viewer)
    if settings.navigation_report is not None:
        # navigate drives the representatives chosen here, so it runs after this report and writes its own
        md_path, html_path = settings.navigation_report
        lines += ["## Navigation in simulation", "",
                  "The navigate stage teaches and repeats the route in this world with the representatives above "
                  f"(and best-fused); it runs after this report. Its table and figures: [{md_path}]({md_path}) "
                  f"(self-contained: {html_path}).", ""]
    md = "\n".join(lines)
    timing = "\n".join([f"# Seconds: {meta['dataset']}", "", *timing_markdown(reps, inputs.score_dicts),
                        *stage_timing_sections(inputs.methods)])
    return Report(md, markdown_to_html(md, embedded, f"report {meta['dataset']}"), analysis.to_dict(), figures,
                  f"{fig_dir}/{FAILURES}", f"representatives: {', '.join(reps)}", timing)


def unscored_report(inputs: ReportInputs, settings: ReportSettings) -> Report:
    """The report of a dataset without ground truth: what was aligned and how fast, and a sample of pairs with
    their estimates (per method, the combination that decided most pairs, and the baseline)."""
    rect, meta = inputs.rect, inputs.rect.meta
    scores = {k: Scores.from_dict(v) for k, v in inputs.score_dicts.items()}
    table = pd.DataFrame([{"combination": k, "pairs": s.n_pairs, "undecided": s.n_undecided}
                          for k, s in scores.items()]).set_index("combination")
    times = pd.DataFrame([{"combination": k, "ms/pair": round(1e3 * s.total_s, 1), "pairs/s": round(s.fps, 2)}
                          for k, s in scores.items()]).set_index("combination")
    best: dict[str, str] = {}
    for k, s in scores.items():
        if k != settings.baseline and (s.method not in best or s.n_undecided < scores[best[s.method]].n_undecided):
            best[s.method] = k
    frames = _scored_frames(inputs)
    shown = [k for k in [settings.baseline, *best.values()] if k in frames]
    figures: dict[str, bytes] = {}
    lines = [f"# Alignment report: {meta['dataset']}", "",
             f"- dataset: {meta['n_images']} images ({meta['n_places']} places x {meta['n_traversals']} traversals), "
             f"{meta['n_eval_pairs']} evaluation pairs, aligned at {int(meta['eval_width'])} px wide",
             "- no ground truth was given: the pairs were aligned, not scored (no errors, failures or statistics; "
             "add a ground-truth file to score them)", "",
             "## Pairs aligned per combination", "", to_markdown(table), "",
             f"Seconds per pair: [{inputs.timing_file}]({inputs.timing_file}).", ""]
    lines += failure_sections(rect, frames, shown, settings.viewer, inputs.detections_of, inputs.figures_dir,
                              figures)
    md = "\n".join(lines)
    timing = "\n".join([f"# Seconds: {meta['dataset']}", "", "## Seconds per pair", "", to_markdown(times), "",
                        *stage_timing_sections(inputs.methods)])
    return Report(md, markdown_to_html(md, figures, f"report {meta['dataset']}"),
                  {"ground_truth": False, "representatives": []}, figures, inputs.figures_dir,
                  f"no ground truth was given, {len(shown)} combinations shown", timing)
