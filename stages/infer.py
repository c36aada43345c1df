"""Stage `infer`: each fold's detector on the images of that fold's evaluation pairs.

``python -m stages.infer +method=optflow``. Writes ``<results>/<dataset>/seeds/<seed>/detections/<method>/fold<k>.json``
(image id -> scores, boxes, RLE masks at the evaluation resolution, and the seconds the network took on that one
image) filtered as in the study (``conf/infer.yaml``), and ``gallery.png``: map | query pairs with detections.
The work is ``landmarks.detect.infer_folds.detect_method``.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig

from landmarks.artifacts.commands import dataset_args, no_detector_line
from landmarks.artifacts.errors import require
from landmarks.artifacts.rectified import Rectified, read_provenance
from landmarks.detect.infer_folds import InferenceSettings, detect_method
from landmarks.detect.weights import WeightsError
from stages.cli import StageError, layout_of, selected_methods, stage_main, task_overrides
from stages.detector_glue import detector_spec


def run(cfg: DictConfig) -> None:
    if cfg.get("method") is not None and cfg.method.impl is None:
        raise StageError(no_detector_line(cfg.method.name, cfg.pipeline.methods))
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    torch.set_num_threads(int(cfg.infer.threads))
    i = cfg.infer
    settings = InferenceSettings(float(i.min_score), float(i.max_area_fraction), float(i.mask_threshold),
                                 str(i.precision))
    for name in selected_methods(cfg):
        # The models, named with the command that trains them (this dataset, method and seed), before any work.
        models, train = layout.model_of(name), rect.command("stages.train", f"+method={name}", f"seed={layout.seed}")
        if models.is_dir():
            rect.check_made_from(models, read_provenance(models), train)
        for fold in rect.folds:
            require(models / f"{layout.fold(fold.index)}.pt", train, dvc=False)
        try:
            print(detect_method(layout, rect, name, detector_spec(cfg), settings).line(name))
        except WeightsError as exc:
            raise StageError(str(exc)) from None


main = stage_main(run)

if __name__ == "__main__":
    main()
