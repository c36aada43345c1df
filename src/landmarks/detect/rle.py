"""``Detections`` as plain JSON-friendly dicts, masks as COCO RLE (``landmarks.masks.rle``).

An RLE is ``{"size": [H, W], "counts": str}``, exactly what ``pycocotools.mask`` produces (column-major runs,
compressed into a string), with ``counts`` decoded from bytes to str so it goes into JSON as it is.
"""

from __future__ import annotations


import numpy as np

from landmarks.detect.detections import Detections
from landmarks.masks.rle import decode, encode

__all__ = ["encode", "decode", "detections_to_dict", "detections_from_dict"]


def detections_to_dict(detections: Detections) -> dict:
    """``Detections`` -> a JSON-friendly dict: image_shape, scores, boxes (lists of floats), masks (RLEs)."""
    return {
        "image_shape": list(detections.image_shape),
        "scores": detections.scores.tolist(),
        "boxes": detections.boxes.tolist(),
        "masks": encode(detections.masks),
    }


def detections_from_dict(data: dict) -> Detections:
    """The inverse of ``detections_to_dict``."""
    shape = tuple(data["image_shape"])
    return Detections(np.asarray(data["scores"]), np.asarray(data["boxes"]), decode(data["masks"], shape))
