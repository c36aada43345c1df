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
