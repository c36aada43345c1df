"""The stages' glue for the detector (not a stage): the configured ``DetectorSpec``. Apart from ``cli`` so that
only the stages that build a detector (train, pretrain, infer, navigate) run the detector's code: the code
stage's digests follow imports, and a stage that never builds a detector should not re-run when it changes."""

from __future__ import annotations

import functools

import hydra.utils
from omegaconf import DictConfig

from stages.cli import resolve_path


def detector_spec(cfg: DictConfig):
    """The configured detector: ``model.builder``'s ``_target_``, its pretrained weights, the run's seed."""
    from landmarks.detect.detector import DetectorSpec  # torch: only for the stages that build a detector

    weights = cfg.model.get("weights")
    return DetectorSpec(functools.partial(hydra.utils.instantiate, cfg.model.builder, _convert_="all"),
                        resolve_path(weights) if weights else None, int(cfg.seed))


def live_detector_of(cfg: DictConfig, model_path):
    """The trained detector at ``model_path`` with the study's filters (conf/infer.yaml), as a robot runs it:
    ``(detect, model, filters)``; navigate drives with it, teach stores it in the route map."""
    import torch

    from landmarks.detect.detector import live_detector, load_detector  # torch: once a model is there

    torch.set_num_threads(int(cfg.infer.threads))
    model = load_detector(detector_spec(cfg), model_path)
    inf = cfg.infer
    filters = {"min_score": float(inf.min_score), "max_area_fraction": float(inf.max_area_fraction),
               "mask_threshold": float(inf.mask_threshold), "precision": str(inf.precision)}
    return live_detector(model, **filters), model, filters
