"""Instance masks as COCO run-length encodings (RLE), and ``Detections`` as plain JSON-friendly dicts.

An RLE is ``{"size": [H, W], "counts": str}``, exactly what ``pycocotools.mask`` produces (column-major runs,
compressed into a string), with ``counts`` decoded from bytes to str so it goes into JSON as it is.
"""

from __future__ import annotations

import numpy as np
from pycocotools import mask as mask_utils

from landmarks.types.detections import Detections

__all__ = ["encode", "decode", "detections_to_dict", "detections_from_dict"]


def encode(masks: np.ndarray) -> list[dict]:
    """(N, H, W) bool masks -> N RLE dicts ``{"size": [H, W], "counts": str}``."""
    masks = np.asarray(masks, dtype=bool)
    if masks.ndim != 3:
        raise ValueError(f"expected (N, H, W) masks, got shape {masks.shape}")
    if len(masks) == 0:
        return []
    # pycocotools wants an (H, W, N) uint8 array in Fortran (column-major) order.
    rles = mask_utils.encode(np.asfortranarray(masks.transpose(1, 2, 0).astype(np.uint8)))
    return [{"size": [int(s) for s in r["size"]], "counts": r["counts"].decode("ascii")} for r in rles]


def decode(rles: list[dict], shape: tuple[int, int] | None = None) -> np.ndarray:
    """N RLE dicts -> (N, H, W) bool masks. ``shape`` = (H, W) is needed only when ``rles`` is empty, and must
    match the RLEs' size when both are given."""
    if not rles:
        if shape is None:
            raise ValueError("decoding zero RLEs needs the mask shape")
        return np.zeros((0, *shape), dtype=bool)
    sizes = {tuple(r["size"]) for r in rles}
    if len(sizes) != 1 or (shape is not None and tuple(shape) not in sizes):
        raise ValueError(f"RLEs of sizes {sorted(sizes)} do not match one shape {shape}")
    coco = [{"size": list(r["size"]), "counts": r["counts"].encode("ascii")} for r in rles]
    return mask_utils.decode(coco).transpose(2, 0, 1).astype(bool)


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
