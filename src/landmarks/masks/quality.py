"""Mask quality against ground-truth object labels (the synthetic world knows which pixels are static structure).

For the masks of one image: precision = fraction of mask area on static structures; recall = fraction of the
static-structure area (in the region the method looks at) covered; dynamic = fraction of mask area on dynamic
objects, which a good landmark method avoids. Areas are of the union of an image's instance masks.
"""

from __future__ import annotations

import numpy as np


def mask_quality(masks: np.ndarray, static: np.ndarray, dynamic: np.ndarray, region: np.ndarray | None = None) -> dict:
    """Pixel counts for one image; sum them over images, then call :func:`quality_ratios`.

    masks: (N, H, W) bool. static/dynamic: (H, W) bool ground truth. region: (H, W) bool where recall is
    counted (default everywhere).
    """
    union = np.asarray(masks, bool).any(axis=0) if len(masks) else np.zeros(static.shape, bool)
    region = np.ones(static.shape, bool) if region is None else region
    return {
        "mask_px": int(union.sum()),
        "on_static_px": int((union & static).sum()),
        "on_dynamic_px": int((union & dynamic).sum()),
        "static_px": int((static & region).sum()),
        "static_covered_px": int((union & static & region).sum()),
    }


def quality_ratios(counts: dict) -> dict:
    """precision, recall and dynamic fraction from summed :func:`mask_quality` counts (NaN where undefined)."""

    def ratio(a, b):
        return float(counts[a]) / counts[b] if counts[b] else float("nan")

    return {
        "precision": ratio("on_static_px", "mask_px"),
        "recall": ratio("static_covered_px", "static_px"),
        "dynamic_fraction": ratio("on_dynamic_px", "mask_px"),
    }
