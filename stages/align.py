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
from landmarks.artifacts.commands import dataset_args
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
    task_overrides,
    uses_detections,
)


def run_combination(cfg: DictConfig, layout: Layout, rect: Rectified, combo: Combination) -> None:
    aligner_cfg = component(cfg, "aligner", combo.aligner)
    aligner = build_component(aligner_cfg.impl)
    detections = None
    if uses_detections(aligner_cfg):
        if combo.method == cfg.pipeline.baseline.method:
            raise StageError(needs_detections_line(cfg, combo))
        detections = load_detections(layout.detections_of(combo.method), rect,
                                     layout.detections_timing(combo.method))
    frame = align_pairs(rect, aligner, detections, desc=combo.name)
    frame["settings"] = aligner_settings_hash(cfg, combo.aligner)  # which settings made these rows (score checks)
    out = layout.alignment_csv(combo.method, combo.aligner)
    rect.check_unchanged()  # a rectify that swapped the folder meanwhile: no CSV mixing two datasets
    write_alignment(layout, combo, frame)
    print(alignment_line(combo.name, frame, out))


def needs_detections_line(cfg: DictConfig, combo: Combination) -> str:
    """Why the baseline's method (no detections) cannot run ``combo.aligner``, and the fix: another method where
    ``+method=`` picked it, else the aligner's role (the combination is pipeline.baselines', from that role)."""
    methods = ", ".join(cfg.pipeline.methods)
    if cfg.get("method") is not None:
        return (f"+method={combo.method} is the baseline's method (no detections), but aligner {combo.aligner!r} needs "
                f"detections: pick one of pipeline.methods ({methods}) with +method=...")
    return (f"aligner {combo.aligner!r} needs detections, but it is in pipeline.baselines (run with the baseline's "
            f"method {combo.method!r}, no detections): give conf/aligner/{combo.aligner}.yaml `role: extra` (or "
            f"`role: study` with a column) instead of `role: baseline`, then run `python -m stages.params`")


def no_combination_line(cfg: DictConfig) -> str:
    """Why the picks match no combination: ``selected_combinations`` is empty only for a ``+method=`` without an
    aligner that is neither a mask method of the pipeline nor the baseline's (whose aligners are pipeline.baselines)."""
    p = cfg.pipeline
    method = cfg.method.name if cfg.get("method") is not None else None
    if method is None:
        return "the pipeline lists no combination (pipeline.methods, aligners and baselines are empty)"
    if method == p.baseline.method:
        return (f"+method={method} is the baseline's method and pipeline.baselines is empty: pick an aligner too "
                f"(+aligner=...)")
    return (f"+method={method} is not in pipeline.methods ({', '.join(p.methods)}) nor the baseline's method "
            f"({p.baseline.method}): pick one of them, or an aligner too (+method={method} +aligner=...)")


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    combos = selected_combinations(cfg)
    if not combos:
        raise StageError(no_combination_line(cfg))
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    for combo in combos:
        run_combination(cfg, layout, rect, combo)


main = stage_main(run)

if __name__ == "__main__":
    main()
