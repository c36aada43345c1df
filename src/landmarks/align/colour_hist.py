"""Colour histogram descriptor (CH): each detection is described by the grayscale histogram of its masked pixels.

As the mean colour aligner (C), with a ``bins``-bin histogram of the grayscale values over [0, 256), normalised
to sum 1 (so regions of different size compare), and a configurable histogram distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from landmarks.align.base import Alignment
from landmarks.align.matching import check_matcher, euclidean_distances
from landmarks.align.regions import DetectionAligner, Regions, align_by_descriptors, gray

DISTANCES = ("l2", "l1", "chi2", "hellinger", "intersection")


def gray_histograms(img: np.ndarray, masks: np.ndarray, bins: int) -> np.ndarray:
    """(K, bins) float64 histograms of the grayscale values under each of the K non-empty masks, each summing to 1."""
    g = gray(img)
    hists = np.array([np.histogram(g[m], bins=bins, range=(0, 256))[0] for m in masks], np.float64)
    hists = hists.reshape(len(masks), bins)
    return hists / np.maximum(hists.sum(axis=1, keepdims=True), 1.0)


def histogram_distances(query_h: np.ndarray, map_h: np.ndarray, distance: str) -> np.ndarray:
    """(Q, M) distances between rows of normalised histograms.

    l2, l1: Minkowski; chi2: sum (a - b)^2 / (a + b) over the bins where a + b > 0; hellinger:
    sqrt(1 - sum sqrt(a b)) (Bhattacharyya-based); intersection: 1 - sum min(a, b).
    """
    if distance == "l2":
        return euclidean_distances(query_h, map_h)
    a, b = query_h[:, None, :], map_h[None, :, :]
    if distance == "l1":
        return np.abs(a - b).sum(-1)
    if distance == "chi2":
        total = a + b
        return np.where(total > 0, (a - b) ** 2 / np.where(total > 0, total, 1.0), 0.0).sum(-1)
    if distance == "hellinger":
        return np.sqrt(np.maximum(1.0 - np.sqrt(a * b).sum(-1), 0.0))
    if distance == "intersection":
        return 1.0 - np.minimum(a, b).sum(-1)
    raise ValueError(f"distance must be one of {DISTANCES}, got {distance!r}")


@dataclass(frozen=True, kw_only=True)
class ColourHistAligner(DetectionAligner):
    """CH aligner. bins: histogram bins over [0, 256); distance: one of ``DISTANCES`` (``l2``, what a plain
    descriptor matcher computes, by default); matcher/ratio/max_dy_px/reference_width: as ``MeanColourAligner``.
    ``votes`` of the result: the number of matches."""

    bins: int = 50
    distance: str = "l2"
    matcher: str = "mutual"
    ratio: float = 0.8
    max_dy_px: float = 30.0

    def __post_init__(self) -> None:
        check_matcher(self.matcher)
        if self.distance not in DISTANCES:
            raise ValueError(f"distance must be one of {DISTANCES}, got {self.distance!r}")

    def align(
        self, map_img: np.ndarray, query_img: np.ndarray, map_r: Regions, query_r: Regions, s: float
    ) -> Alignment:
        dist = histogram_distances(
            gray_histograms(query_img, query_r.masks, self.bins),
            gray_histograms(map_img, map_r.masks, self.bins),
            self.distance,
        )
        return align_by_descriptors(map_r.xy, query_r.xy, dist, self.matcher, self.ratio, self.max_dy_px * s)
