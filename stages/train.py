"""Stage `train`: a Mask R-CNN per mask method and fold, trained on that fold's generated masks.

``python -m stages.train +method=optflow``. Writes ``<results>/<dataset>/seeds/<seed>/models/<method>/fold<k>.pt``
(weights) and ``metrics.json``, and logs every epoch with DVCLive under ``.../training/<method>/fold<k>/``
(``dvc plots show`` draws the curves); the detector trains at the evaluation resolution (``rectify.pyramid_levels``).
Interrupted training resumes from its last epoch: a checkpoint per epoch is kept under ``train.checkpoints``
(``landmarks.detect.checkpoint``). The work is ``landmarks.detect.train_folds.train_method``.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts.commands import dataset_args, no_detector_line
from landmarks.artifacts.rectified import Rectified
from landmarks.detect.train_folds import TrainingFailed, TrainingSettings, train_method
from landmarks.detect.weights import WeightsError
from stages.cli import StageError, layout_of, resolve_path, selected_methods, stage_main, task_overrides
from stages.detector_glue import detector_spec


def run(cfg: DictConfig) -> None:
    if cfg.get("method") is not None and cfg.method.impl is None:
        raise StageError(no_detector_line(cfg.method.name, cfg.pipeline.methods))
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    torch.set_num_threads(int(cfg.train.threads))
    settings = TrainingSettings.of(OmegaConf.to_container(cfg.train, resolve=True),
                                   OmegaConf.to_container(cfg.model, resolve=True), cfg.seed,
                                   resolve_path(cfg.train.checkpoints))
    for name in selected_methods(cfg):
        try:
            results = train_method(layout, rect, name, detector_spec(cfg), settings)
        except (WeightsError, TrainingFailed) as exc:
            raise StageError(str(exc)) from None
        for fold, r in results.items():
            f = r["final"]
            per = ", ".join(f"{c} {m['segm_map']:.3f} ({m['n_val']})" for c, m in r["final_by_condition"].items())
            print(f"{name} {fold}: {r['n_train']} train / {r['n_val']} val images, {r['seconds_per_epoch']:.1f} "
                  f"s/epoch, epoch {r['model_epoch']} of {r['stopped_epoch']}, "
                  f"bbox mAP {f.get('bbox_map', float('nan')):.3f}, segm mAP {f.get('segm_map', float('nan')):.3f}"
                  + (f"; segm mAP by condition (val images): {per}" if per else ""))


main = stage_main(run)

if __name__ == "__main__":
    main()
