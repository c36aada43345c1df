"""Stage `ceiling_align`: one aligner handed the synthetic world's own static instances instead of a detector's
(``landmarks.evaluate.studies.ceiling``), over every evaluation pair: one row of the ceiling study.

``python -m stages.ceiling_align +aligner=<a> [dataset=synthetic]`` reads the rectified artifact (its label images:
a dataset without them is one line), takes each evaluation image's static instances as detections
(``studies.ceiling.min_area_fraction`` and ``max_area_fraction``), runs the align stage's loop with them and writes
``<results>/<dataset>/studies/<studies.ceiling.name>/world-<a>.csv``, the align stage's table. Its seconds are apart,
under ``<results>/timing/<studies.ceiling.name>/<dataset>/align/``, outside the dataset's timing folder, which score
and report read. DVC runs it once per aligner of ``studies.ceiling.aligners``, so that a changed aligner re-runs its
own row only; the `ceiling` stage makes the figures from every row.
"""

from __future__ import annotations

from omegaconf import DictConfig

from landmarks.align.pairs import alignment_line
from landmarks.artifacts import Combination
from landmarks.artifacts.alignments import write_alignment
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.rectified import Rectified
from landmarks.evaluate.studies.ceiling import ORACLE, align_with, oracle_detections, oracle_layout
from stages.cli import StageError, aligner_settings_hash, build_component, layout_of, stage_main, task_overrides


def run(cfg: DictConfig) -> None:
    study = cfg.studies.ceiling
    if cfg.get("aligner") is None:
        raise StageError(f"name the aligner: +aligner=<one of studies.ceiling.aligners {list(study.aligners)}>")
    name = str(cfg.aligner.name)
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    detections = oracle_detections(rect, min_area_fraction=float(study.min_area_fraction),
                                   max_area_fraction=float(study.max_area_fraction))
    combo = Combination(ORACLE, name)
    frame = align_with(rect, {name: build_component(cfg.aligner.impl)}, detections)[combo.name]
    frame["settings"] = aligner_settings_hash(cfg, name)  # as the align stage records them (ceiling checks them)
    rect.check_unchanged()  # a rectify that swapped the folder meanwhile: nothing mixing two datasets
    out, _ = write_alignment(oracle_layout(layout, str(study.name)), combo, frame)
    print(alignment_line(combo.name, frame, out))


main = stage_main(run)

if __name__ == "__main__":
    main()
