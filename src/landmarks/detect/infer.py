"""Running the detector: images in, ``Detections`` out, filtered as in the study.

Images are H x W x 3 uint8 RGB at the evaluation resolution, i.e. already down the Gaussian pyramid
(``landmarks.data.rectify.pyramid_down``), the same resolution the detector was trained on; the detections are in
those images' pixels. ``detect(..., levels=k)`` takes working-resolution images and applies ``pyramid_down(image,
k)`` itself; the detections are then still at the evaluation resolution.

The study's filters (``filter_detections``): keep detections scoring at least 0.5, and drop those whose mask
covers more than a third of the image (the area of the thresholded mask, not of the box). A pixel belongs to
a mask where the predicted mask probability is at least 0.5.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from torchvision.models.detection import MaskRCNN

from landmarks.data.rectify import pyramid_down
from landmarks.detect.precision import mixed_precision
from landmarks.types.detections import Detections


def to_tensor(image: np.ndarray) -> torch.Tensor:
    """H x W x 3 uint8 -> 3 x H x W float32 in [0, 1], the input torchvision's detection models expect."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"expected an H x W x 3 uint8 image, got {image.dtype} of shape {image.shape}")
    return torch.from_numpy(np.ascontiguousarray(image)).permute(2, 0, 1).float().div_(255.0)


def to_detections(output: dict[str, torch.Tensor], shape: tuple[int, int], mask_threshold: float) -> Detections:
    """One image's torchvision output (``scores``, ``boxes``, ``masks`` probabilities pasted at the image's
    ``shape``) as ``Detections`` with float32 scores and boxes (bfloat16 ones under autocast become float32) and
    boolean masks (probability >= mask_threshold)."""
    masks = output["masks"]  # (N, 1, H, W)
    if len(masks) == 0:
        return Detections.empty(*shape)
    return Detections(
        output["scores"].float().cpu().numpy(),
        output["boxes"].float().cpu().numpy(),
        (masks[:, 0] >= mask_threshold).cpu().numpy(),
    )


@torch.inference_mode()
def predict(
    model: MaskRCNN,
    images: Sequence[np.ndarray],
    *,
    batch_size: int = 4,
    mask_threshold: float = 0.5,
    min_score: float | None = None,
    precision: str,
) -> list[Detections]:
    """The model's raw detections for each image (unfiltered, except by ``min_score`` when given).

    Runs in eval mode on the model's device and restores the model's training/eval mode afterwards.
    min_score: when given, detections scoring below it never reach the mask head; this saves most of the
        inference time and gives the same detections at or above min_score (NMS only lets a box suppress
        lower-scoring ones). Without it the model's own ``box_score_thresh`` (0.05 by default) applies.
    precision: ``"float32"``, ``"bfloat16"`` (autocast mixed precision) or ``"auto"`` (``precision`` module).
    """
    device = next(model.parameters()).device
    was_training = model.training
    saved_thresh = model.roi_heads.score_thresh
    model.eval()
    try:
        if min_score is not None:
            # torchvision keeps scores strictly above its threshold; we keep scores >= min_score.
            model.roi_heads.score_thresh = max(saved_thresh, math.nextafter(min_score, -math.inf))
        results = []
        for start in range(0, len(images), batch_size):
            batch = images[start : start + batch_size]
            with mixed_precision(model, precision, device):
                outputs = model([to_tensor(image).to(device) for image in batch])
            results.extend(to_detections(o, image.shape[:2], mask_threshold) for o, image in zip(outputs, batch))
        return results
    finally:
        model.roi_heads.score_thresh = saved_thresh
        model.train(was_training)


def filter_detections(
    detections: Detections, *, min_score: float, max_area_fraction: float
) -> Detections:
    """Keep detections with ``score >= min_score`` whose mask covers at most ``max_area_fraction`` of the image
    and at least one pixel (an empty mask gives an aligner nothing to work with). No defaults: the filters are
    conf/infer.yaml's."""
    h, w = detections.image_shape
    area = detections.masks.sum(axis=(1, 2))
    keep = (detections.scores >= min_score) & (area <= max_area_fraction * h * w) & (area > 0)
    return Detections(detections.scores[keep], detections.boxes[keep], detections.masks[keep])


def detect(
    model: MaskRCNN,
    images: Sequence[np.ndarray],
    *,
    min_score: float,
    max_area_fraction: float,
    mask_threshold: float,
    batch_size: int = 4,
    levels: int = 0,
    precision: str,
) -> list[Detections]:
    """Filtered detections for each image (see the module docstring for resolutions and filters).

    levels: 0: ``images`` are at the evaluation resolution. k > 0: they are at the working resolution, and go
        ``k`` steps down the pyramid first (the rectified artifact's ``pyramid_levels``).
    precision: as for ``predict``.
    """
    images = [pyramid_down(image, levels) for image in images] if levels else images
    raw = predict(model, images, batch_size=batch_size, mask_threshold=mask_threshold, min_score=min_score,
                  precision=precision)
    return [filter_detections(d, min_score=min_score, max_area_fraction=max_area_fraction) for d in raw]
