"""Detections of landmarks in one image: what the detector produces and every landmark aligner consumes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Detections:
    """N landmark detections in an image of size H x W.

    scores: (N,) float32 confidences in [0, 1].
    boxes: (N, 4) float32 boxes ``x0, y0, x1, y1`` in pixels.
    masks: (N, H, W) bool instance masks.
    """

    scores: np.ndarray
    boxes: np.ndarray
    masks: np.ndarray

    def __post_init__(self) -> None:
        self.scores = np.asarray(self.scores, dtype=np.float32).reshape(-1)
        self.boxes = np.asarray(self.boxes, dtype=np.float32).reshape(-1, 4)
        self.masks = np.asarray(self.masks, dtype=bool)
        n = len(self.scores)
        if self.masks.ndim != 3 or len(self.boxes) != n or len(self.masks) != n:
            raise ValueError(
                f"inconsistent detections: {n} scores, {len(self.boxes)} boxes, masks of shape {self.masks.shape}"
            )

    def __len__(self) -> int:
        return len(self.scores)

    @classmethod
    def empty(cls, height: int, width: int) -> "Detections":
        return cls(np.zeros(0), np.zeros((0, 4)), np.zeros((0, height, width), bool))

    @classmethod
    def from_masks(cls, masks: np.ndarray, scores: np.ndarray | None = None) -> "Detections":
        """Build detections from instance masks; boxes are the masks' bounding boxes (empty masks dropped)."""
        masks = np.asarray(masks, dtype=bool)
        keep = masks.any(axis=(1, 2))
        masks = masks[keep]
        scores = np.ones(len(masks), np.float32) if scores is None else np.asarray(scores, np.float32)[keep]
        boxes = np.zeros((len(masks), 4), np.float32)
        for i, m in enumerate(masks):
            ys, xs = np.nonzero(m)
            boxes[i] = (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
        return cls(scores, boxes, masks)

    @property
    def image_shape(self) -> tuple[int, int]:
        return int(self.masks.shape[1]), int(self.masks.shape[2])
