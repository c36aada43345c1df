"""Stage `report`: the study's statistics, tables and figures for one dataset, as Markdown and self-contained HTML.

Reads the alignment CSVs and ``scores.json``; writes ``report.md``, ``report.html`` (images embedded), ``stats.json``
and ``figures/*.png`` under ``<results>/<dataset>/``. Every number is traceable: the report names the dataset's size,
the hash of the composed parameters and the git revision that produced it.
"""

from __future__ import annotations

import dataclasses
import io
import json

import matplotlib
import numpy as np

matplotlib.use("Agg")

from omegaconf import DictConfig

from landmarks.artifacts import require
from landmarks.artifacts.alignments import (
    check_scores_provenance,
    load_alignments,
    load_runs,
)
from landmarks.artifacts.atomic import (
    atomic_dir,
    write_bytes_atomic,
    write_json_atomic,
    write_text_atomic,
)
from landmarks.artifacts.rectified import Rectified
from landmarks.evaluate.analysis import analyse, cdf_bands
from landmarks.evaluate.errors import Scores, cdf_grid
from landmarks.evaluate.figures import (
    plot_cdf_grid,
    plot_error_by_hour,
    plot_error_distribution,
)
from landmarks.evaluate.html import markdown_to_html
from landmarks.evaluate.tables import (
    condition_table,
    scores_table,
    statistics_markdown,
    to_markdown,
    verdict_markdown,
)
from stages.cli import (
    StageError,
    all_combinations,
    git_revision,
    layout_of,
    params_hash,
    scored_combinations,
    stage_main,
)
from stages.report_failures import failure_sections, write_unscored_report
from stages.report_masks import mask_sections
from stages.summary import write_summary


def figure_png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def condition_sections(rect, runs, errors, reps, baseline, reference, scaling, figures) -> list[str]:
    """The report's "By condition" section (pairs labelled by rectify: "<map>-<query>" conditions): errors and
    failure rates per condition of the representatives and the baseline, a CDF grid per condition, and the error
    against the query's hour per representative. Adds its figures to ``figures``; [] without labels."""
    if runs.conditions is None:
        return []
    cond = np.asarray(runs.conditions).astype(str)
    shown = list(dict.fromkeys(reps + [baseline]))
    shown = [k for k in shown if k in errors]
    threshold = scaling["threshold_px"] * scaling["width"] / scaling["reference_width"]
    lines = ["## By condition", "",
             "Pairs labelled by the conditions of their map and query (`<map>-<query>`; day / twilight / night by the "
             "sun's elevation, seasons on the real sets); representatives and the baseline:", "",
             to_markdown(condition_table({k: runs.errors(k) for k in shown}, cond, shown, threshold)), ""]
    for label in dict.fromkeys(cond.tolist()):
        name = f"figures/cdf_grid_{''.join(c if c.isalnum() or c in '-_' else '_' for c in label)}.png"
        sub = {k: runs.errors(k)[:, cond == label].ravel() for k in runs.estimate}
        figures[name] = figure_png(plot_cdf_grid(sub, representatives=reps, baseline=baseline, references=[reference],
                                                 title=f"{rect.meta['dataset']}: error CDFs, {label}", **scaling))
        lines += [f"![error CDFs {label}]({name})", ""]
    hours = np.array([rect.record_by_id[p.query_id].time / 3600.0 % 24.0 for p in rect.eval_pairs])
    figures["figures/error_by_hour.png"] = figure_png(
        plot_error_by_hour({k: runs.errors(k) for k in shown}, hours, conditions=cond, **scaling))
    lines += ["![error against the query's hour](figures/error_by_hour.png)", ""]
    return lines


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    require(layout.scores, "python -m stages.score")
    score_dicts = json.loads(layout.scores.read_text())
    check_scores_provenance(score_dicts, rect, layout.scores)
    scores = {k: Scores.from_dict(v) for k, v in score_dicts.items()}
    s = cfg.score
    # The failure viewer shows the pairs of the first training seed (its detections and alignments).
    viewer_layout = layout.for_seed(int(cfg.pipeline.seeds[0]))
    frames = {k: f for k, f in load_alignments(viewer_layout, scored_combinations(cfg)).items() if k in scores}
    if not rect.meta.get("has_ground_truth", True):
        return write_unscored_report(cfg, viewer_layout, rect, scores, frames)
    runs = load_runs(layout, rect, scored_combinations(cfg), cfg.pipeline.seeds)
    runs = runs.with_constant(s.reference.name, s.reference.shift_px)
    runs = dataclasses.replace(runs, estimate={k: v for k, v in runs.estimate.items() if k in scores})
    if not runs.estimate:
        raise StageError(f"{layout.alignment}: no alignment results for the scored combinations")
    width = float(rect.meta["eval_width"])
    scaling = dict(threshold_px=s.failure_px, width=width, reference_width=s.reference_width)
    errors = {k: runs.errors(k).ravel() for k in runs.estimate}
    baseline = f"{cfg.pipeline.baseline.method}-{cfg.pipeline.baseline.aligner}"
    # Representatives come from the study's combinations; extra aligners (fused) are scored but not ranked, so the
    # study's tables keep their 29 combinations.
    boot = dict(n_resamples=s.bootstrap.resamples, seed=s.bootstrap.seed, level=s.bootstrap.level)
    analysis = analyse(runs, study=[c.name for c in all_combinations(cfg, extras=False)], baseline=baseline,
                       reference=s.reference.name, tie_tolerance=s.tie_tolerance, alpha=s.alpha,
                       n_permutations=s.permutations, **boot, **scaling)
    reps = analysis.representatives
    grid = cdf_grid(s.cdf_max_px, s.cdf_step_px, width=width, reference_width=s.reference_width)
    band = cdf_bands(dataclasses.replace(runs, estimate={k: runs.estimate[k] for k in reps + [s.reference.name]}),
                     grid, **boot)
    bands = {k: (g["error_px"].to_numpy(), g["cdf_low"].to_numpy(), g["cdf_high"].to_numpy())
             for k, g in band.groupby("combination", sort=False)}

    figures = {}
    figures["figures/cdf_grid.png"] = figure_png(plot_cdf_grid(errors, representatives=reps, baseline=baseline,
                                                               references=[s.reference.name], bands=bands,
                                                               title=f"{rect.meta['dataset']}: error CDFs", **scaling))
    figures["figures/errors_representatives.png"] = figure_png(
        plot_error_distribution({k: errors[k] for k in reps}, title="absolute error per representative", **scaling))
    by_condition = condition_sections(rect, runs, errors, reps, baseline, s.reference.name, scaling, figures)
    for name, data in figures.items():
        write_bytes_atomic(layout.root / name, data)

    meta = rect.meta
    lines = [
        f"# Alignment report: {meta['dataset']}",
        "",
        f"- dataset: {meta['n_images']} images ({meta['n_places']} places x {meta['n_traversals']} traversals), "
        f"{meta['n_eval_pairs']} evaluation pairs in {meta['n_folds']} fold(s), evaluated at {int(width)} px wide",
        f"- failure threshold: {cfg.score.failure_px:g} px at {cfg.score.reference_width} px wide "
        f"({scaling['threshold_px'] * width / cfg.score.reference_width:g} px here)",
        f"- parameters hash: {params_hash(cfg)}; git revision: {git_revision()}",
        f"- training seeds: {', '.join(str(k) for k in analysis.seeds)} (`pipeline.seeds`); statistical units: "
        "places (a pair's place is its map image's place)",
        "",
        verdict_markdown(analysis),
        "",
        "## Error CDFs",
        "",
        f"Bands: {100 * s.bootstrap.level:g} % pointwise bootstrap intervals (places resampled), representatives panel; "
        f"dotted grey: the no-information reference ({s.reference.name}, shift {s.reference.shift_px:g} px).",
        "",
        "![error CDFs](figures/cdf_grid.png)",
        "",
        *statistics_markdown(analysis, scores, score_dicts),
        *by_condition,
        "![errors per representative](figures/errors_representatives.png)",
        "",
        "## All combinations",
        "",
        to_markdown(scores_table(scores)[["n_pairs", "n_undecided", "mean_error_px", "median_error_px", "failure_rate",
                                          "auc_at_threshold", "total_s"]]),
        "",
    ]
    lines += mask_sections(cfg, layout, figures)
    viewer: dict[str, bytes] = {}
    lines += failure_sections(cfg, viewer_layout, rect, frames, [k for k in reps if k in frames], viewer)
    with atomic_dir(layout.figures / "failures") as out:  # no stale panels of earlier representatives
        for name, data in viewer.items():
            write_bytes_atomic(out / name.rsplit("/", 1)[1], data)
    figures.update(viewer)
    if cfg.dataset.loader._target_.endswith("synthetic_dataset"):
        # navigate drives the representatives chosen here, so it runs after this report and writes its own
        lines += ["## Navigation in simulation", "",
                  "The navigate stage teaches and repeats the route in this world with the representatives above "
                  "(and best-fused); it runs after this report. Its table and figures: "
                  "[navigation/report.md](navigation/report.md) (self-contained: navigation/report.html).", ""]
    md = "\n".join(lines)
    write_text_atomic(layout.report, md)
    write_text_atomic(layout.report.with_suffix(".html"), markdown_to_html(md, figures, f"report {meta['dataset']}"))
    write_json_atomic(layout.root / "stats.json", analysis.to_dict())
    write_summary(cfg)
    print(f"report -> {layout.report} (+ .html); representatives: {', '.join(reps)}")


main = stage_main(run)

if __name__ == "__main__":
    main()
