"""Qualitative figures: instance masks overlaid on images, tiled into a gallery image (uint8 RGB arrays)."""

from __future__ import annotations

import colorsys

import cv2
import numpy as np


def instance_colours(n: int) -> np.ndarray:
    """n well-separated RGB colours (golden-ratio hues), uint8, deterministic."""
    hues = (np.arange(n) * 0.618033988749895) % 1.0
    return np.array([[int(255 * c) for c in colorsys.hsv_to_rgb(h, 0.9, 1.0)] for h in hues], np.uint8).reshape(-1, 3)


def overlay_masks(image: np.ndarray, masks: np.ndarray, alpha: float = 0.45, outline: bool = True) -> np.ndarray:
    """``image`` (H, W, 3 uint8) with each of ``masks`` (N, H, W bool) tinted in its own colour and outlined."""
    out = image.astype(np.float32).copy()
    colours = instance_colours(len(masks))
    for m, c in zip(masks, colours):
        out[m] = (1 - alpha) * out[m] + alpha * c
    out = out.astype(np.uint8)
    if outline:
        for m, c in zip(masks, colours):
            contours, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            cv2.drawContours(out, contours, -1, tuple(int(v) for v in c), 1)
    return out


def tile(rows: list[list[np.ndarray]], gap: int = 4, background: int = 255) -> np.ndarray:
    """Tile equally sized RGB images into a grid (each inner list one row), ``gap`` px apart."""
    if not rows or not rows[0]:
        return np.full((1, 1, 3), background, np.uint8)
    h, w = rows[0][0].shape[:2]
    ncols = max(len(r) for r in rows)
    canvas = np.full((len(rows) * (h + gap) - gap, ncols * (w + gap) - gap, 3), background, np.uint8)
    for i, row in enumerate(rows):
        for j, img in enumerate(row):
            if img.shape[:2] != (h, w):
                img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
            canvas[i * (h + gap): i * (h + gap) + h, j * (w + gap): j * (w + gap) + w] = img
    return canvas


def label(image: np.ndarray, text: str) -> np.ndarray:
    """A copy of ``image`` with ``text`` written in its top-left corner (white on a dark box)."""
    out = image.copy()
    scale = max(0.35, image.shape[1] / 900)
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    cv2.rectangle(out, (0, 0), (tw + 6, th + base + 6), (20, 20, 20), -1)
    cv2.putText(out, text, (3, th + 3), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return out
