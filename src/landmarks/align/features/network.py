"""What the learned backends share: features that remember their image's size, an image as a network's input, and
torch's thread count set for one call."""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import torch

from landmarks.align.features.base import Features


@dataclass(frozen=True)
class SizedFeatures(Features):
    """Features with the (width, height) of the image they come from: LightGlue normalises keypoint positions by
    it, so map and query keypoints are compared in the same frame."""

    size: tuple[int, int]


def image_tensor(img: np.ndarray) -> torch.Tensor:
    """An H x W x 3 RGB (or H x W gray, repeated to RGB) uint8 image as a (1, 3, H, W) float32 tensor in [0, 1]."""
    image = torch.from_numpy(np.ascontiguousarray(img, np.float32) / 255.0)
    image = image.permute(2, 0, 1) if image.ndim == 3 else image[None].expand(3, -1, -1)
    return image[None].contiguous()


@contextmanager
def torch_threads(threads: int):
    """torch's intra-op threads set to ``threads`` inside, the caller's setting restored after; no autograd."""
    saved = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        with torch.inference_mode():
            yield
    finally:
        torch.set_num_threads(saved)


def keep_inside(xy: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """Which of the (N, 2) keypoint positions lie inside the H x W bool ``mask`` (all, without a mask)."""
    if mask is None:
        return np.ones(len(xy), bool)
    h, w = mask.shape
    col = np.clip(np.round(xy[:, 0]).astype(int), 0, w - 1)
    row = np.clip(np.round(xy[:, 1]).astype(int), 0, h - 1)
    return np.asarray(mask, bool)[row, col]


@dataclass(frozen=True, kw_only=True)
class LazyNetwork:
    """A frozen backend whose network ``build()`` makes on first use, in evaluation mode, and that pickles without
    it (the parallel launchers send aligners to other processes; each builds its own)."""

    _model: list = field(default_factory=list, init=False, repr=False, compare=False)

    def build(self) -> torch.nn.Module:
        raise NotImplementedError

    def model(self) -> torch.nn.Module:
        if not self._model:
            self._model.append(self.build().eval())
        return self._model[0]

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_model"] = []
        return state
