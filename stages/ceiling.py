"""Stage `ceiling`: the aligners handed the synthetic world's own static instances instead of a detector's
(``landmarks.evaluate.studies.ceiling``), against the ground truth and the reference baselines on the same pairs.

``python -m stages.ceiling [dataset=synthetic]`` reads the rectified artifact (its label images: a dataset without
them is one line) and the reference alignments (``studies.ceiling.references``, each with the baseline method:
``layout.alignment_csv``), runs each of ``studies.ceiling.aligners`` over every evaluation pair with the instances
as detections, and writes under ``layout.studies`` (``<results>/<dataset>/studies/``): ``ceiling.json`` (the
figures per combination and condition), ``ceiling.md`` (their tables) and ``ceiling/world-<aligner>.csv`` (the
align stage's tables). Their seconds are apart, so that every other output has the same bytes on every run: under
``<results>/timing/ceiling/<dataset>/align/``, outside the dataset's timing folder, which score and report read.
"""

from __future__ import annotations

import dataclasses

from omegaconf import DictConfig, OmegaConf

from landmarks.align.pairs import alignment_line
from landmarks.artifacts import Combination, Layout, require
from landmarks.artifacts.alignments import load_runs, write_alignment
from landmarks.artifacts.atomic import write_json_atomic, write_text_atomic
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.rectified import Rectified
from landmarks.evaluate.settings import ScoreSettings
from landmarks.evaluate.studies.ceiling import (
    ORACLE,
    align_with,
    ceiling_document,
    ceiling_figures,
    ceiling_markdown,
    oracle_detections,
    oracle_summary,
    with_alignments,
)
from stages.cli import aligner_settings_hash, build_component, component, layout_of, stage_main, task_overrides


def study_layout(layout: Layout, name: str) -> Layout:
    """The layout whose ``alignment_csv(ORACLE, a)`` is ``<dataset>/<studies>/<name>/world-<a>.csv`` and whose
    ``alignment_timing_csv`` is under ``<results>/timing/<name>/<dataset>/`` (``write_alignment``'s two files;
    seed-free, as the oracle is). The seconds stay outside the dataset's timing folder, which score and report read
    (as navigate's do)."""
    names, dataset = layout.names, layout.root.name
    return dataclasses.replace(layout, root=layout.results_root, baseline_method=ORACLE, names={
        **names, "alignment": f"{dataset}/{names['studies']}/{name}", "timing": f"{names['timing']}/{name}/{dataset}"})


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
    names = [str(a) for a in study.aligners]
    aligners = {a: build_component(component(cfg, "aligner", a).impl) for a in names}
    frames = align_with(rect, aligners, detections)
    for a in names:
        frames[f"{ORACLE}-{a}"]["settings"] = aligner_settings_hash(cfg, a)  # as the align stage records them
    score = ScoreSettings.from_dict(OmegaConf.to_container(cfg.score, resolve=True))
    width = float(rect.meta["eval_width"])
    figures = ceiling_figures(with_alignments(runs, frames, [p.pair_id for p in rect.eval_pairs]), list(frames),
                              [ref.name for ref in references], threshold_px=score.threshold_at(width),
                              **score.bootstrap)
    oracle = oracle_summary(detections, min_area_fraction=float(study.min_area_fraction),
                            max_area_fraction=float(study.max_area_fraction))
    rect.check_unchanged()  # a rectify that swapped the folder meanwhile: nothing mixing two datasets
    own = study_layout(layout, str(study.name))
    for a in names:
        out, _ = write_alignment(own, Combination(ORACLE, a), frames[f"{ORACLE}-{a}"])
        print(alignment_line(f"{ORACLE}-{a}", frames[f"{ORACLE}-{a}"], out))
    for folder in {own.alignment_csv(ORACLE, "x").parent, own.alignment_timing_csv(ORACLE, "x").parent}:
        for stale in folder.glob(f"{ORACLE}-*.csv"):  # an aligner no longer listed
            if stale.stem.split("-", 1)[1] not in names:
                stale.unlink()
    md = layout.studies / f"{study.name}.md"
    write_text_atomic(md, ceiling_markdown(figures, oracle, width=width))
    write_json_atomic(layout.studies / f"{study.name}.json",
                      ceiling_document(figures, oracle, width=width, rectified=rect.identity))
    print(f"ceiling -> {md}, {md.with_suffix('.json')}")


main = stage_main(run)

if __name__ == "__main__":
    main()
