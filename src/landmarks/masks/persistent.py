"""Persistent: landmark masks from what the robot's own repeats re-find across conditions (beyond the study).

For each place, over all its training traversals:

1. local features of every image (the strongest feature aligner's backend, conf's ``matcher``), at the working
   width (``feature_width``) and in the upper part of the image (``keep_top``);
2. for each target image, its features matched with every other traversal's by the aligner's own rules; a match is
   evidence only when it agrees with the pair's consensus shift (the inliers of the aligner's vote): no ground
   truth is used (``landmarks.masks.coobservation``);
3. a keypoint becomes a landmark seed when at least ``min_refound`` of the other traversals re-find it and at least
   ``min_conditions`` distinct conditions see it (the image's own included; capped at the conditions the place was
   seen under). A mover gives matches off the consensus, a structure of one condition too few conditions;
4. seeds are grouped into instances by region growing over superpixels (OpenCV's SLICO): a superpixel holding at
   least ``min_seeds`` seeds is landmark, and neighbouring landmark superpixels of similar mean colour (CIELAB
   distance at most ``colour_tolerance``) form one instance, so that neighbouring objects of other colours stay
   apart;
5. each instance larger than ``min_area`` is refined by GrabCut (``landmarks.masks.refine.grabcut``) inside the
   upper part of the image.

With two traversals (stromovka: summer and winter) co-observation is one pair: a seed is any inlier of that pair's
vote, ``min_refound`` cannot tell more from less persistent, and a place seen under one condition only keeps every
inlier. docs/persistent.md says what that gives.

Pixel parameters are at 640 wide (areas at 640 x 320) and scale with the image. Conditions come from the records
(``ImageRecord.condition``: the synthetic world's sun, the real sets' seasons, the ``condition`` column of a user's
``times.csv``); unlabelled images count as one condition.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import cv2
import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from landmarks.data.records import DataError, ImageRecord
from landmarks.masks.base import MaskJob, MaskResult, by_place, empty_masks, job_images, scale_area, scale_length
from landmarks.masks.coobservation import co_observe, persistent
from landmarks.masks.refine import grabcut


def superpixels(img: np.ndarray, size: float, ruler: float) -> np.ndarray:
    """(H, W) int32 SLICO superpixel labels of an RGB uint8 image, regions about ``size`` pixels across."""
    lab = cv2.cvtColor(img, cv2.COLOR_RGB2LAB)
    slic = cv2.ximgproc.createSuperpixelSLIC(lab, algorithm=cv2.ximgproc.SLICO, region_size=max(2, int(round(size))),
                                             ruler=float(ruler))
    slic.iterate(10)
    return slic.getLabels().astype(np.int32)


def neighbours(labels: np.ndarray) -> np.ndarray:
    """(E, 2) int: each pair of 4-neighbouring superpixels once, smaller id first."""
    right = np.stack([labels[:, :-1].ravel(), labels[:, 1:].ravel()], 1)
    down = np.stack([labels[:-1].ravel(), labels[1:].ravel()], 1)
    edges = np.unique(np.sort(np.concatenate([right, down]), axis=1), axis=0)
    return edges[edges[:, 0] != edges[:, 1]]


def grow(edges: np.ndarray, seeds: np.ndarray, usable: np.ndarray, colours: np.ndarray, tolerance: float,
         steps: int) -> np.ndarray:
    """(n,) bool: the seed superpixels and those reached from them in at most ``steps`` steps, each step to a usable
    neighbour whose mean colour lies within ``tolerance`` of the superpixel it grows from."""
    close = np.linalg.norm(colours[edges[:, 0]] - colours[edges[:, 1]], axis=1) <= tolerance
    edges = edges[close & usable[edges[:, 0]] & usable[edges[:, 1]]]
    region = seeds.copy()
    for _ in range(steps):
        reach = np.zeros_like(region)
        reach[edges[region[edges[:, 0]], 1]] = True
        reach[edges[region[edges[:, 1]], 0]] = True
        if not (reach & ~region).any():
            break
        region |= reach
    return region


def grow_regions(labels: np.ndarray, selected: np.ndarray, colours: np.ndarray, tolerance: float) -> list[np.ndarray]:
    """Groups of selected superpixels: 4-neighbouring selected superpixels whose mean colours lie within
    ``tolerance`` of each other are joined (transitively: the connected components of that graph, scipy's
    ``connected_components``). Returns the groups' superpixel ids, ordered by their smallest id."""
    edges = neighbours(labels)
    edges = edges[selected[edges[:, 0]] & selected[edges[:, 1]]]
    edges = edges[np.linalg.norm(colours[edges[:, 0]] - colours[edges[:, 1]], axis=1) <= tolerance]
    n = len(selected)
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, component = connected_components(graph, directed=False)
    ids = np.flatnonzero(selected)
    groups: dict[int, list[int]] = {}
    for i in ids:  # ascending ids: each group's first member is its smallest, and groups come in that order
        groups.setdefault(int(component[i]), []).append(int(i))
    return [np.array(g) for g in groups.values()]


@dataclass(frozen=True, kw_only=True)
class PersistentMasks:
    """Instance masks of what the other traversals of a place re-find under several conditions.

    Parameters (no defaults: conf/method/persistent.yaml's)
    ----------
    matcher : a feature aligner (``landmarks.align.sift.FeatureMatchVote``: ``features``, ``match_pairs``, ``vote``)
        Its features, matching rules and vote give the co-observation; conf passes the strongest baseline's.
    feature_width : int or None
        Width the features are computed and matched at; None: the images' own (the working width).
    keep_top : float
        Fraction of the image height, from the top, where features and masks may lie.
    inlier_px : float
        A match agrees with its pair's consensus shift within this many pixels (at 640 wide).
    min_pair_votes : int
        A pair whose vote has fewer votes is no evidence (no consensus).
    min_refound : float
        Fraction of the other traversals of the place that must re-find a seed.
    min_conditions : int
        Distinct conditions that must see a seed (capped at those the place was seen under).
    superpixel_size, superpixel_ruler : float
        SLICO's region size (pixels at 640 wide) and compactness.
    min_seeds : int
        Seeds a superpixel must hold to be landmark.
    colour_tolerance : float
        Largest CIELAB distance (OpenCV's 8-bit Lab) between the mean colours of two neighbouring landmark
        superpixels of one instance.
    grow_steps : int
        How many superpixels deep a seed superpixel's region grows into neighbours of similar colour (within
        ``colour_tolerance`` of the superpixel it grows from).
    min_area : float
        Instances must be larger than this (pixels at 640 x 320).
    grabcut_iterations : int
        GrabCut iterations on each instance; 0: none.
    grabcut_band : float
        Width of GrabCut's probable-background band (pixels at 640 wide).
    seed : int
        GrabCut's k-means seed.
    """

    matcher: Any
    feature_width: int | None
    keep_top: float
    inlier_px: float
    min_pair_votes: int
    min_refound: float
    min_conditions: int
    superpixel_size: float
    superpixel_ruler: float
    min_seeds: int
    colour_tolerance: float
    grow_steps: int
    min_area: float
    grabcut_iterations: int
    grabcut_band: float
    seed: int

    def __post_init__(self) -> None:
        if not 0 < self.keep_top <= 1:
            raise ValueError(f"PersistentMasks: keep_top must be in (0, 1], got {self.keep_top}")
        if not 0 <= self.min_refound <= 1:
            raise ValueError(f"PersistentMasks: min_refound is a fraction in [0, 1], got {self.min_refound}")

    def plan(self, records: Sequence[ImageRecord]) -> list[MaskJob]:
        """One job per place seen in more than one traversal, ``targets`` = its images by traversal; the images of
        a place seen once get no masks (``base.unplanned``)."""
        return [MaskJob(tuple(r.image_id for r in group)) for group in by_place(records).values()
                if len({r.traversal for r in group}) > 1]

    def run(self, job: MaskJob, images: Mapping[str, np.ndarray], records: Mapping[str, ImageRecord]) -> MaskResult:
        """Masks of the job's targets; every image of the job (context included) is evidence. The table has one row
        per target: ``place``, ``image_id``, ``condition``, ``keypoints``, ``seeds``, ``masks`` and
        ``mean_refound`` (the mean fraction of the other traversals that re-found a keypoint)."""
        imgs, h, w = job_images(job, images)
        missing = [i for i in job.image_ids if i not in records]
        if missing:
            raise DataError(f"PersistentMasks: no record for images {missing}")
        recs = [records[i] for i in job.image_ids]
        allowed = np.zeros((h, w), bool)
        allowed[: max(1, int(round(h * self.keep_top)))] = True
        fw = w if self.feature_width is None else min(self.feature_width, w)
        factor = w / fw
        feats = [self._features(img, fw) for img in imgs]
        rows, masks = [], {}
        for k, image_id in enumerate(job.image_ids):
            if image_id not in job.targets:
                continue
            others = [t for t in range(len(recs)) if recs[t].traversal != recs[k].traversal]
            observed = co_observe(self.matcher, feats[k], [feats[t] for t in others],
                                  [recs[t].condition for t in others], fw, scale_length(self.inlier_px, fw),
                                  self.min_pair_votes)
            seeds = persistent(observed, recs[k].condition, self.min_refound, self.min_conditions)
            masks[image_id] = self.group(imgs[k], observed.xy[seeds] * factor, allowed)
            rows.append({"place": recs[k].place, "image_id": image_id, "condition": recs[k].condition,
                         "keypoints": len(observed.xy), "seeds": int(seeds.sum()), "masks": len(masks[image_id]),
                         "mean_refound": float(observed.refound.mean() / max(1, len(others))) if len(observed.xy)
                         else 0.0})
        return MaskResult(masks, pd.DataFrame(rows))

    def _features(self, img: np.ndarray, width: int):
        h, w = img.shape[:2]
        height = max(1, int(round(h * width / w)))
        small = img if width == w else cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA)
        region = np.zeros((height, width), bool)
        region[: max(1, int(round(height * self.keep_top)))] = True
        return self.matcher.features(small, region)

    def group(self, img: np.ndarray, seeds_xy: np.ndarray, allowed: np.ndarray) -> np.ndarray:
        """(N, H, W) bool instance masks grown from the seed points ``seeds_xy`` ((n, 2) x, y at the image's size)."""
        h, w = allowed.shape
        if not len(seeds_xy):
            return empty_masks(h, w)
        labels = superpixels(img, scale_length(self.superpixel_size, w), self.superpixel_ruler)
        n = int(labels.max()) + 1
        x = np.clip(np.round(seeds_xy[:, 0]).astype(int), 0, w - 1)
        y = np.clip(np.round(seeds_xy[:, 1]).astype(int), 0, h - 1)
        counts = np.bincount(labels[y, x], minlength=n)
        flat = labels.ravel()
        size = np.maximum(np.bincount(flat, minlength=n), 1)
        usable = np.bincount(flat, weights=allowed.ravel(), minlength=n) / size > 0.5
        lab = cv2.cvtColor(img, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float64)
        colours = np.stack([np.bincount(flat, weights=lab[:, c], minlength=n) for c in range(3)], 1) / size[:, None]
        selected = grow(neighbours(labels), (counts >= self.min_seeds) & usable, usable, colours,
                        self.colour_tolerance, self.grow_steps)
        min_area = scale_area(self.min_area, h, w)
        band = max(1, int(round(scale_length(self.grabcut_band, w))))
        out = []
        for group in grow_regions(labels, selected, colours, self.colour_tolerance):
            region = np.isin(labels, group) & allowed
            if region.sum() <= min_area:
                continue
            if self.grabcut_iterations > 0:
                region = grabcut(img, region, band, self.grabcut_iterations, allowed, self.seed)
            out.append(region)
        return np.stack(out) if out else empty_masks(h, w)
