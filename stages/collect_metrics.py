"""Stage `collect_metrics`: the mask-quality and detector-training figures of every method, in one DVC metrics file.

Reads each method's ``masks/<method>/metrics.json`` and ``models/<method>/metrics.json`` (written by
generate_masks and train) and writes ``<results>/<dataset>/method_metrics.json`` (``pipeline.layout.method_metrics``):
``{"masks": {method: {...}}, "detector": {method: {"seed<s>": {fold: {...}}}}, "detector_over_seeds": ...}``
over the training seeds of ``pipeline.seeds``, so that `dvc metrics show` and
`dvc metrics diff` compare mask precision/recall and validation mAP between experiments like the scores
(landmarks.artifacts.metrics).
"""

from __future__ import annotations

from omegaconf import DictConfig

from landmarks.artifacts.atomic import write_json_atomic
from landmarks.artifacts.metrics import method_metrics
from stages.cli import layout_of, selected_methods, stage_main


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    path = layout.method_metrics
    write_json_atomic(path, method_metrics(layout, selected_methods(cfg), list(cfg.pipeline.seeds)))
    print(f"collect_metrics -> {path}")


main = stage_main(run)

if __name__ == "__main__":
    main()
