"""A detector to train or to run: the configured Mask R-CNN, seeded, with its pretrained or trained weights."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch
from torchvision.models.detection import MaskRCNN

from landmarks.artifacts.errors import require
from landmarks.detect.weights import WeightsError, load_state_dict
from landmarks.types.detections import Detections


@dataclass(frozen=True)
class DetectorSpec:
    """How to build the detector: ``builder(weights=...)`` makes the untrained model (``model.build_model`` with
    the configured arguments); ``weights``: the pretrained file it starts from (None: from scratch); ``seed``:
    seeds the model's initialisation, which is part of the seeded run."""

    builder: Callable[..., MaskRCNN]
    weights: Path | None
    seed: int


def build_detector(spec: DetectorSpec) -> MaskRCNN:
    """The untrained detector. A missing weights file: ``WeightsError`` naming it and the command that fetches it."""
    if spec.weights is not None and not Path(spec.weights).is_file():
        raise WeightsError(f"{spec.weights}: weights file missing; run `python -m stages.fetch_weights` "
                           "(or set model.weights=null)")
    torch.manual_seed(spec.seed)
    return spec.builder(weights=str(spec.weights) if spec.weights is not None else None)


def train_command(spec: DetectorSpec, path: Path) -> str:
    """The train stage's command that writes the fold model ``path`` (``<models>/<method>/<fold>.pt``, of
    ``spec``'s seed); without the dataset's arguments (``Rectified.command`` adds them)."""
    return f"python -m stages.train +method={Path(path).parent.name} seed={spec.seed}"


def load_detector(spec: DetectorSpec, path: Path, rerun: str | None = None) -> MaskRCNN:
    """The trained detector of ``path`` (a fold's ``.pt``), in eval mode. Built exactly as for training (same
    pretrained layout, e.g. frozen batch norm), then the trained weights. ``WeightsError`` (one line naming the
    file) for a damaged file or one that does not fit the model. ``rerun``: the command that trains it (default:
    ``train_command``), which a missing file's line names."""
    require(path, rerun or train_command(spec, path))
    model = build_detector(spec)
    try:
        model.load_state_dict(load_state_dict(path))
    except RuntimeError as exc:
        raise WeightsError(f"{path}: checkpoint does not fit the configured model ({str(exc).splitlines()[0]})") from None
    return model.eval()


def live_detector(model: MaskRCNN, *, min_score: float, max_area_fraction: float, mask_threshold: float,
                  precision: str) -> Callable[[list], list[Detections]]:
    """``images -> [Detections]`` with the study's filters, at the evaluation resolution (a robot's detector)."""
    from landmarks.detect.infer import detect

    return lambda images: detect(model, images, min_score=min_score, max_area_fraction=max_area_fraction,
                                 mask_threshold=mask_threshold, precision=precision)
