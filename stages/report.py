"""Stage `report`: the study's statistics, tables and figures for one dataset, as Markdown and self-contained HTML.

Reads the alignment CSVs and ``scores.json``; writes ``report.md``, ``report.html`` (images embedded), ``stats.json``
and ``figures/*.png`` under ``<results>/<dataset>/``. Every number is traceable: the report names the dataset's size,
the hash of the composed parameters and the git revision that produced it.
"""

from __future__ import annotations

import hashlib
import io
import json
import subprocess

import matplotlib

matplotlib.use("Agg")

from omegaconf import DictConfig, OmegaConf

from landmarks.evaluate.errors import Scores
from landmarks.evaluate.figures import plot_cdf_grid, plot_error_distribution
from landmarks.evaluate.stats import difference_test, meaningfulness_tests, rank_aligners
from landmarks.evaluate.tables import error_table, meaningfulness_table, scores_table, timing_table, to_markdown

from stages.common import PROJECT_ROOT, Layout, StageError, atomic_dir, require, stage_main, write_bytes_atomic, write_json_atomic, write_text_atomic
from stages.rectified import Rectified
from stages.score import load_alignments
from stages.html_report import markdown_to_html
from stages.report_failures import failure_sections, write_unscored_report
from stages.report_masks import mask_sections
from stages.summary import write_summary


def params_hash(cfg: DictConfig) -> str:
    """sha256 of the composed, resolved configuration (minus Hydra's own settings), first 12 hex digits."""
    text = json.dumps(OmegaConf.to_container(cfg, resolve=True), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def git_revision() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=PROJECT_ROOT, capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PROJECT_ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("+uncommitted" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def figure_png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def run(cfg: DictConfig) -> None:
    layout = Layout.of(cfg)
    rect = Rectified.open(layout.rectified)
    require(layout.scores, "python -m stages.score")
    scores = {k: Scores.from_dict(v) for k, v in json.loads(layout.scores.read_text()).items()}
    frames = {k: f for k, f in load_alignments(cfg, layout).items() if k in scores}
    if not frames:
        raise StageError(f"{layout.alignment}: no alignment results for the scored combinations")
    if not rect.meta.get("has_ground_truth", True):
        return write_unscored_report(cfg, layout, rect, scores, frames)
    width = float(rect.meta["eval_width"])
    scaling = dict(threshold_px=cfg.score.failure_px, width=width, reference_width=cfg.score.reference_width)
    errors = {k: (f["estimate_px"] - f["gt_px"]).abs().to_numpy() for k, f in frames.items()}
    baseline = f"{cfg.pipeline.baseline.method}-{cfg.pipeline.baseline.aligner}"
    # Representatives come from the study's combinations; extra aligners (fused) are scored but not ranked, so the
    # study's tables keep their 29 combinations.
    extras = set(cfg.pipeline.extra_aligners)
    study = {k: e for k, e in errors.items() if k.split("-", 1)[1] not in extras}
    ranking = rank_aligners(study, tolerance=cfg.score.tie_tolerance, baseline=baseline if baseline in errors else None, **scaling)
    reps = ranking.loc[ranking["representative"], "combination"].tolist()
    meaning = meaningfulness_tests({k: (frames[k]["estimate_px"].to_numpy(), frames[k]["gt_px"].to_numpy()) for k in reps},
                                   alpha=cfg.score.alpha, include=reps, **scaling)
    passed = [k for k, m in meaning.items() if m.passed]
    kruskal = difference_test(errors, include=passed, alpha=cfg.score.alpha)

    figures = {}
    figures["figures/cdf_grid.png"] = figure_png(plot_cdf_grid(errors, representatives=reps, baseline=baseline,
                                                               title=f"{rect.meta['dataset']}: error CDFs", **scaling))
    figures["figures/errors_representatives.png"] = figure_png(
        plot_error_distribution({k: errors[k] for k in reps}, title="absolute error per representative", **scaling))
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
        "",
        "## Error CDFs",
        "",
        "![error CDFs](figures/cdf_grid.png)",
        "",
        "## Table 1: is the estimate meaningful? (OLS of estimate on ground truth, failures removed, Šidák level)",
        "",
        to_markdown(meaningfulness_table(meaning)),
        "",
        f"Kruskal-Wallis across the {len(passed)} meaningful representatives: "
        + (f"H = {kruskal.h:.3f}, p = {kruskal.p_value:.3g}" if kruskal.note == "" else kruskal.note),
        "",
        "## Table 2: mean absolute error per representative",
        "",
        to_markdown(error_table(scores, reps)),
        "",
        "![errors per representative](figures/errors_representatives.png)",
        "",
        "## Table 3: seconds per pair and frames per second per representative",
        "",
        to_markdown(timing_table(scores, reps)),
        "",
        "## All combinations",
        "",
        to_markdown(scores_table(scores)[["n_pairs", "n_undecided", "mean_error_px", "median_error_px", "failure_rate",
                                          "auc_at_threshold", "total_s"]]),
        "",
    ]
    lines += mask_sections(cfg, layout, figures)
    viewer: dict[str, bytes] = {}
    lines += failure_sections(cfg, layout, rect, frames, reps, viewer)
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
    write_json_atomic(layout.root / "stats.json", {
        "representatives": reps,
        "meaningfulness": {k: m.to_dict() for k, m in meaning.items()},
        "kruskal_wallis": kruskal.to_dict(),
    })
    write_summary(cfg)
    print(f"report -> {layout.report} (+ .html); representatives: {', '.join(reps)}")


main = stage_main(run)

if __name__ == "__main__":
    main()
