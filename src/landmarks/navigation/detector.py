"""A trained detector for the robot: rebuilt as it was trained, its weights loaded, as a live ``Detector``.

(Stands in for the checkpoint loading that moves into ``landmarks.detect``; one of the two goes when they meet.)
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import torch
from torch import nn

from landmarks.artifacts import ArtifactError
from landmarks.detect.infer import detect
from landmarks.detect.weights import WeightsError, load_state_dict
from landmarks.navigation.teach_map import Detector


def load_detector(checkpoint: Path, build_model: Callable[[], nn.Module], threads: int) -> nn.Module:
    """The detector of ``checkpoint`` in eval mode on ``threads`` CPU threads. ``build_model`` builds it exactly as
    for training (the same pretrained weights: they decide the batch-norm type), then the trained weights load."""
    torch.set_num_threads(int(threads))
    model = build_model()
    try:
        model.load_state_dict(load_state_dict(checkpoint))
    except WeightsError as exc:
        raise ArtifactError(str(exc)) from None
    except RuntimeError as exc:
        raise ArtifactError(f"{checkpoint}: checkpoint does not fit the configured model "
                            f"({str(exc).splitlines()[0]})") from None
    return model.eval()


def live_detector(model: nn.Module, *, min_score: float, max_area_fraction: float, mask_threshold: float,
                  precision: str) -> Detector:
    """``images -> [Detections]`` with the study's filters, at the evaluation resolution."""
    return lambda images: detect(model, images, min_score=min_score, max_area_fraction=max_area_fraction,
                                 mask_threshold=mask_threshold, precision=precision)
