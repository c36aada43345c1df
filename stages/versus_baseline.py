"""Stage `versus_baseline`: every combination against the strongest baseline and SIFT, per pair condition and over
all pairs (``landmarks.evaluate.studies.versus_baseline``).

Reads the rectified pairs and the alignment CSVs of every scored combination (``stages.cli.scored_combinations``,
plus ``studies.versus_baseline.extra_combinations``) for every seed of ``pipeline.seeds``, checked as the score stage
checks them (``landmarks.artifacts.alignments.load_runs``: made from this rectified artifact with the aligner
settings conf/ composes now, on every evaluation pair). A combination not aligned yet is left out with a note.
Writes ``<layout.studies>/<name>.json``, ``<name>.md`` (one table per condition) and ``<name>.png`` (the error CDFs,
a panel per condition).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts import Combination
from landmarks.artifacts.alignments import load_runs
from landmarks.artifacts.atomic import write_bytes_atomic, write_json_atomic, write_text_atomic
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.rectified import Rectified
from landmarks.evaluate.figures import figure_png
from landmarks.evaluate.studies.versus_baseline import VersusSettings, versus_baselines, versus_figure, versus_markdown
from stages.cli import StageError, aligner_settings_hash, layout_of, scored_combinations, stage_main, task_overrides


def run(cfg: DictConfig) -> None:
    study = cfg.studies.versus_baseline
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    method = cfg.pipeline.baseline.method
    references = list(dict.fromkeys(Combination(method, a).name for a in study.against))
    extra = [Combination(*name.split("-", 1)) for name in study.extra_combinations]
    combos = list(dict.fromkeys([*scored_combinations(cfg), *extra,
                                 *(Combination(method, a) for a in study.against)]))
    seeds = [int(s) for s in cfg.pipeline.seeds]
    aligned = [c for c in combos if any(layout.for_seed(s).alignment_csv(c.method, c.aligner).is_file() for s in seeds)]
    missing = [c.name for c in combos if c not in aligned]
    if missing:
        print(f"note: not aligned yet, left out ({len(missing)}): {', '.join(missing)}")
    hashes = {a: aligner_settings_hash(cfg, a) for a in dict.fromkeys(c.aligner for c in scored_combinations(cfg))
              if any(c.aligner == a for c in aligned)}
    settings = {c.name: hashes[c.aligner] for c in scored_combinations(cfg) if c in aligned}
    runs = load_runs(layout, rect, aligned, seeds, settings)  # none aligned: its one line
    present = [r for r in references if r in runs.estimate]
    for r in references:
        if r not in present:
            print(f"note: baseline {r} is not aligned for every seed; no comparison against it")
    if not present:
        raise StageError(f"{layout.root}: no baseline to compare with ({', '.join(references)} not aligned); run "
                         f"`{rect.command('stages.align', f'+method={method}', f'+aligner={study.against[0]}')}` first")
    result = versus_baselines(runs, present, VersusSettings.from_dict(OmegaConf.to_container(study, resolve=True)),
                              width=float(rect.meta["eval_width"]), dataset=rect.meta["dataset"],
                              missing=[*missing, *(c.name for c in aligned if c.name not in runs.estimate)])
    png = figure_png(versus_figure(result, runs))
    for c in result.conditions:
        best = next((n for n in c.order() if n not in present), None)
        ref = present[0]
        line = f"{c.condition}: {c.n_pairs} pairs, {ref} {c.scores[ref].mean_error_px:.2f} px mean"
        if best is not None:
            v = c.versus[ref][best]
            line += (f"; best other {best} {c.scores[best].mean_error_px:.2f} px ({v.difference.estimate:+.2f} "
                     f"[{v.difference.low:+.2f}, {v.difference.high:+.2f}], Holm p {v.test.p_adjusted:.2g})")
        print(line)
    rect.check_unchanged()
    out = layout.studies / study.name
    write_json_atomic(out.with_suffix(".json"), result.to_dict())
    write_text_atomic(out.with_suffix(".md"), versus_markdown(result))
    write_bytes_atomic(out.with_suffix(".png"), png)
    print(f"versus_baseline -> {out}.json, .md, .png: {len(runs.estimate)} combinations against "
          f"{', '.join(present)}")


main = stage_main(run)

if __name__ == "__main__":
    main()
