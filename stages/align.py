"""Stage `align`: every evaluation pair through one or more (method, aligner) combinations.

``python -m stages.align`` runs all combinations of ``pipeline.yaml``; ``+aligner=template`` (and/or
``+method=optflow``) narrows the run; ``-m`` sweeps through the joblib launcher. Each combination writes
``layout.alignment_csv(method, aligner)`` (the same file DVC's matrix stage produces), one row per pair
(``landmarks.align.pairs``: the map side at teach time, the query side per pair), and its seconds in
``layout.alignment_timing_csv(method, aligner)``.
"""

from __future__ import annotations

from omegaconf import DictConfig

from landmarks.align.pairs import align_pairs, alignment_line
from landmarks.artifacts import Combination, Layout
from landmarks.artifacts.alignments import write_alignment
from landmarks.artifacts.detections import load_detections
from landmarks.artifacts.rectified import Rectified
from stages.cli import (
    StageError,
    aligner_settings_hash,
    build_component,
    component,
    layout_of,
    selected_combinations,
    stage_main,
    uses_detections,
)


def run_combination(cfg: DictConfig, layout: Layout, rect: Rectified, combo: Combination) -> None:
    aligner_cfg = component(cfg, "aligner", combo.aligner)
    aligner = build_component(aligner_cfg.impl)
    detections = None
    if uses_detections(aligner_cfg):
        if combo.method == cfg.pipeline.baseline.method:
            raise StageError(f"aligner {combo.aligner!r} needs detections; pick a mask method with +method=...")
        detections = load_detections(layout.detections_of(combo.method), rect,
                                     layout.detections_timing(combo.method))
    frame = align_pairs(rect, aligner, detections, desc=combo.name)
    frame["settings"] = aligner_settings_hash(cfg, combo.aligner)  # which settings made these rows (score checks)
    out = layout.alignment_csv(combo.method, combo.aligner)
    if rect.eval_pairs and frame.empty:
        raise StageError(f"{combo.name}: no pair aligned; the earlier {out} is kept")
    rect.check_unchanged()  # a rectify that swapped the folder meanwhile: no CSV mixing two datasets
    write_alignment(layout, combo, frame)
    print(alignment_line(combo.name, frame, out))


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    combos = selected_combinations(cfg)
    if not combos:
        raise StageError("no combination matches the picked method/aligner")
    for combo in combos:
        run_combination(cfg, layout, rect, combo)


main = stage_main(run)

if __name__ == "__main__":
    main()
