"""Stage `ceiling`: the aligners handed the synthetic world's own static instances instead of a detector's
(``landmarks.evaluate.studies.ceiling``), against the ground truth and the reference baselines on the same pairs.

``python -m stages.ceiling [dataset=synthetic]`` reads the rectified artifact (its label images: a dataset without
them is one line), the reference alignments (``studies.ceiling.references``, each with the baseline method:
``layout.alignment_csv``) and each aligner's row of ``studies.ceiling.aligners``
(``<dataset>/studies/<name>/world-<aligner>.csv``, written by ``python -m stages.ceiling_align +aligner=<a>``; each
must record the aligner's settings now), and writes under ``layout.studies`` (``<results>/<dataset>/studies/``):
``ceiling.json`` (the figures per combination and condition) and ``ceiling.md`` (their tables).
"""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts import Combination, require
from landmarks.artifacts.alignments import (
    check_provenance,
    check_same_pairs,
    check_settings,
    load_alignments,
    load_runs,
)
from landmarks.artifacts.atomic import write_json_atomic, write_text_atomic
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.rectified import Rectified
from landmarks.evaluate.settings import ScoreSettings
from landmarks.evaluate.studies.ceiling import (
    ORACLE,
    ceiling_document,
    ceiling_figures,
    ceiling_markdown,
    oracle_detections,
    oracle_layout,
    oracle_summary,
    with_alignments,
)
from stages.cli import aligner_settings_hash, layout_of, stage_main, task_overrides


def run(cfg: DictConfig) -> None:
    study = cfg.studies.ceiling
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    detections = oracle_detections(rect, min_area_fraction=float(study.min_area_fraction),
                                   max_area_fraction=float(study.max_area_fraction))
    base = str(cfg.pipeline.baseline.method)
    references = [Combination(base, str(a)) for a in dict.fromkeys(study.references)]
    for ref in references:
        require(layout.alignment_csv(ref.method, ref.aligner),
                rect.command("stages.align", f"+method={ref.method}", f"+aligner={ref.aligner}"))
    runs = load_runs(layout, rect, references, [cfg.seed],
                     {ref.name: aligner_settings_hash(cfg, ref.aligner) for ref in references})
    rows = [Combination(ORACLE, str(a)) for a in dict.fromkeys(study.aligners)]
    own = oracle_layout(layout, str(study.name))

    def command_of(name: str) -> str:
        return rect.command("stages.ceiling_align", f"+aligner={name.split('-', 1)[1]}")

    for row in rows:
        require(own.alignment_csv(row.method, row.aligner), command_of(row.name))
    frames = load_alignments(own, rows, rect)
    check_provenance(frames, rect, command_of)
    check_settings(frames, {row.name: aligner_settings_hash(cfg, row.aligner) for row in rows}, command_of)
    ids = [p.pair_id for p in rect.eval_pairs]
    check_same_pairs(frames, ids, command_of)
    score = ScoreSettings.from_dict(OmegaConf.to_container(cfg.score, resolve=True))
    width = float(rect.meta["eval_width"])
    figures = ceiling_figures(with_alignments(runs, frames, ids), list(frames), [ref.name for ref in references],
                              threshold_px=score.threshold_at(width), **score.bootstrap)
    oracle = oracle_summary(detections, min_area_fraction=float(study.min_area_fraction),
                            max_area_fraction=float(study.max_area_fraction))
    rect.check_unchanged()  # a rectify that swapped the folder meanwhile: nothing mixing two datasets
    md = layout.studies / f"{study.name}.md"
    write_text_atomic(md, ceiling_markdown(figures, oracle, width=width))
    write_json_atomic(layout.studies / f"{study.name}.json",
                      ceiling_document(figures, oracle, width=width, rectified=rect.identity))
    print(f"ceiling -> {md}, {md.with_suffix('.json')}")


main = stage_main(run)

if __name__ == "__main__":
    main()
