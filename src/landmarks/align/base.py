"""The common aligner signature.

Every aligner is a callable object configured in its constructor (its parameters come from ``conf/aligner/``):

    aligner(map_img, query_img, map_det, query_det) -> Alignment

Images are H x W x 3 uint8 RGB at the evaluation resolution; ``map_det``/``query_det`` are
``landmarks.types.detections.Detections`` of those images, or None for aligners that use no detections (the SIFT
baseline). The returned shift follows the project's sign: ``x(query) - x(map)`` in pixels at the images' width.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from landmarks.types.detections import Detections


@dataclass(frozen=True)
class Alignment:
    """shift_px: estimated x(query) - x(map). votes: support (matches, votes or detections used).
    ok: False when the aligner could not decide; then shift_px is the documented fallback, 0.0."""

    shift_px: float
    votes: int
    ok: bool

    @classmethod
    def undecided(cls) -> "Alignment":
        """The fallback every aligner returns when it has nothing to go on: no shift, flagged."""
        return cls(0.0, 0, False)


class Aligner(Protocol):
    uses_detections: bool

    def __call__(
        self,
        map_img: np.ndarray,
        query_img: np.ndarray,
        map_det: Detections | None,
        query_det: Detections | None,
    ) -> Alignment: ...


@dataclass(frozen=True)
class TaughtMap:
    """What an aligner keeps of a map image at teach time; the default keeps the image and its detections."""

    image: np.ndarray
    detections: Detections | None


class TeachRepeat:
    """Mixin for aligners that split their work into a map side, done once at teach time (``teach(map_img,
    map_det)``), and a per-frame side (``repeat(taught, query_img, query_det)``): a whole call is the two in turn."""

    def __call__(
        self,
        map_img: np.ndarray,
        query_img: np.ndarray,
        map_det: Detections | None = None,
        query_det: Detections | None = None,
    ) -> Alignment:
        return self.repeat(self.teach(map_img, map_det), query_img, query_det)


def teach(aligner: Aligner, map_img: np.ndarray, map_det: Detections | None) -> object:
    """The map side of ``aligner``'s work on one map image, done once when the path is taught (SIFT: the map's
    keypoints and descriptors, as a robot stores them). Aligners without a ``teach`` method keep the image."""
    method = getattr(aligner, "teach", None)
    return method(map_img, map_det) if method is not None else TaughtMap(map_img, map_det)


def repeat(aligner: Aligner, taught: object, query_img: np.ndarray, query_det: Detections | None) -> Alignment:
    """The per-frame side: align a query image with a map image taught by ``teach``. Gives the same result as
    ``aligner(map_img, query_img, map_det, query_det)``."""
    method = getattr(aligner, "repeat", None)
    if method is not None:
        return method(taught, query_img, query_det)
    return aligner(taught.image, query_img, taught.detections, query_det)
