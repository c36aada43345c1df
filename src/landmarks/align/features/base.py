"""What a feature backend returns: keypoint positions and their descriptors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Features:
    """xy: (N, 2) float32 keypoint positions (x, y) in pixels of the input image; desc: (N, D) float32."""

    xy: np.ndarray
    desc: np.ndarray

    def __len__(self) -> int:
        return len(self.xy)

    @classmethod
    def empty(cls, dim: int) -> "Features":
        return cls(np.zeros((0, 2), np.float32), np.zeros((0, dim), np.float32))
