"""Temporal: landmark masks around local features with a long-period visibility pattern (study, 3.1.3).

For all training traversals of one place:

1. detect local features (SIFT or ORB) in every image and associate them with the features of a reference
   traversal (ratio test, plus a small vertical-difference limit, since the images of a place differ mainly by a
   horizontal shift); this gives a binary visibility series ``v_i(t)`` per reference feature ``i``;
2. keep the features visible in more than ``min_visibility`` of the observations and fit FreMEn of order 2 to
   their series (``landmarks.masks.fremen``);
3. keep the features whose longest selected period lies in ``[period_min, period_max]`` (study: 3.5 h .. 12 h:
   processes long enough, but not the day-night cycle);
4. draw a square around every kept feature in every image where it is seen;
5. split each image's mask into connected components and refine them with GrabCut (``refine.Refinement``).

The reference traversal always sees all of its features (``v_i = 1`` there).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import cv2
import numpy as np

from landmarks.data.records import DataError, ImageRecord
from landmarks.masks import fremen
from landmarks.masks.base import MaskJob, MaskResult, by_place, job_images, scale_length
from landmarks.masks.refine import Refinement


def detect_features(gray: np.ndarray, detector: str, n_features: int, mask: np.ndarray | None = None):
    """Keypoint positions ((n, 2) float ``x, y``) and descriptors (n x d, or None when n = 0)."""
    if detector == "sift":
        extractor = cv2.SIFT_create(nfeatures=n_features)
    else:
        extractor = cv2.ORB_create(nfeatures=n_features)
    keypoints, descriptors = extractor.detectAndCompute(gray, None if mask is None else mask.astype(np.uint8))
    points = np.array([k.pt for k in keypoints], dtype=np.float64).reshape(-1, 2)
    return points, descriptors if len(points) else None


def match_to_reference(
    ref_points: np.ndarray,
    ref_desc: np.ndarray | None,
    points: np.ndarray,
    desc: np.ndarray | None,
    norm: int,
    ratio: float,
    max_dy: float,
) -> np.ndarray:
    """For each reference feature, the index of its match in the other image, or -1.

    A match is the nearest descriptor when it passes Lowe's ratio test against the second nearest and lies
    within ``max_dy`` pixels vertically of the reference feature.
    """
    found = np.full(len(ref_points), -1, np.int64)
    if ref_desc is None or desc is None or len(points) < 2:
        return found
    for pair in cv2.BFMatcher(norm).knnMatch(ref_desc, desc, k=2):
        if len(pair) < 2:
            continue
        best, second = pair
        close = abs(points[best.trainIdx, 1] - ref_points[best.queryIdx, 1]) <= max_dy
        if best.distance < ratio * second.distance and close:
            found[best.queryIdx] = best.trainIdx
    return found


def draw_squares(shape: tuple[int, int], centres: np.ndarray, side: float) -> np.ndarray:
    """Bool mask of axis-aligned squares of ``side`` pixels centred on ``centres`` ((n, 2) ``x, y``)."""
    mask = np.zeros(shape, bool)
    s = max(1, int(round(side)))
    for x, y in centres:
        x0, y0 = int(round(x - s / 2)), int(round(y - s / 2))
        mask[max(0, y0) : max(0, y0 + s), max(0, x0) : max(0, x0 + s)] = True
    return mask


class TemporalMasks:
    """Temporal masks from all training traversals of one place.

    Pixel parameters are at 640 wide (areas at 640 x 320) and scale with the image.

    Parameters
    ----------
    detector : {"sift", "orb"}
        Local features (the study used the feature tracking of its reference [78]; SIFT here by default).
    n_features : int
        At most this many features per image (the study does not say; 1500: most do not survive day to night).
    ratio : float
        Lowe's ratio-test threshold.
    max_dy : float
        Largest vertical difference of a match, pixels at 640 wide.
    reference : int or None
        Traversal whose features are tracked; None (or a traversal missing at a place): the place's first.
        Required, as the period band: they depend on the dataset's sampling (conf/method/temporal.yaml and the
        datasets' ``method_overrides``).
    min_visibility : float
        Keep features seen in more than this fraction of the observations (study: 0.1).
    longest_period, shortest_period : float
        FreMEn's L and S in seconds. L = 1 day follows from the study (its 43200 s upper limit is "the highest
        attainable value below 24 hours", i.e. L / 2); S = 1 h is not given there.
    order : int
        FreMEn order (study: 2).
    period_min, period_max : float
        Window for the longest selected period, seconds (study: 12600 .. 43200).
    square : float
        Side of the square drawn around a kept feature, pixels at 640 wide (study: 40).
    keep_top : float
        Fraction of the image height, from the top, where features are detected (1: all; the study does not
        cut the ground for this method).
    refine : Refinement
        Rough mask -> instance masks (``min_area`` 1500 px at 640 x 320: a single 40 x 40 square passes at a 2:1
        aspect ratio; taller images need a lower value). The study applies no morphology for this method; conf
        closes the gaps between neighbouring squares (radius 6).
    """

    def __init__(
        self,
        refine: Refinement,
        reference: int | None,
        period_min: float,
        period_max: float,
        detector: str = "sift",
        n_features: int = 1500,
        ratio: float = 0.8,
        max_dy: float = 10.0,
        min_visibility: float = 0.1,
        longest_period: float = 86400.0,
        shortest_period: float = 3600.0,
        order: int = 2,
        square: float = 40.0,
        keep_top: float = 1.0,
    ) -> None:
        if detector not in ("sift", "orb"):
            raise ValueError(f"TemporalMasks: detector must be 'sift' or 'orb', got {detector!r}")
        fremen.candidate_omegas(longest_period, shortest_period)  # fail early on bad periods
        self.detector = detector
        self.n_features = n_features
        self.ratio = ratio
        self.max_dy = max_dy
        self.reference = reference
        self.min_visibility = min_visibility
        self.longest_period = longest_period
        self.shortest_period = shortest_period
        self.order = order
        self.period_min = period_min
        self.period_max = period_max
        self.square = square
        self.keep_top = keep_top
        self.refine = refine

    def plan(self, records: Sequence[ImageRecord]) -> list[MaskJob]:
        """One job per place, ``targets`` = its images by traversal. Places seen in a single traversal give no
        job; their images get no masks (``base.unplanned``)."""
        return [
            MaskJob(tuple(r.image_id for r in group))
            for group in by_place(records).values()
            if len({r.traversal for r in group}) > 1
        ]

    def run(
        self, job: MaskJob, images: Mapping[str, np.ndarray], records: Mapping[str, ImageRecord]
    ) -> MaskResult:
        """Masks of the job's targets, and the place's FreMEn table.

        The visibility series use every image of the job (targets and context: all traversals of the place), so
        a caller may draw masks on a subset of a place's images while the models still see all of them.

        The table has one row per feature that passed the visibility filter: ``place``, ``reference_id`` (the
        image whose features are tracked), ``feature_id`` (index among its keypoints), ``x``, ``y`` (position
        there), ``gamma_0``, ``amplitude_k``, ``phase_k``, ``period_k`` (k = 1 .. order, strongest first) and
        ``kept`` (passed the period window, i.e. drawn into the masks).
        """
        imgs, h, w = job_images(job, images)
        missing = [i for i in job.image_ids if i not in records]
        if missing:
            raise DataError(f"TemporalMasks: no record (capture time) for images {missing}")
        recs = [records[i] for i in job.image_ids]
        times = np.array([r.time for r in recs], dtype=np.float64)
        ref = self._reference_index(recs)

        seen, where = self.track(imgs, ref)
        frequent = seen.mean(axis=1) > self.min_visibility
        model = fremen.fit(times, seen[frequent], self.longest_period, self.shortest_period, self.order)
        longest = model.periods.max(axis=1) if len(model) else np.zeros(0)
        periodic = (longest >= self.period_min) & (longest <= self.period_max)

        kept = np.flatnonzero(frequent)[periodic]
        side = scale_length(self.square, w)
        masks = {}
        for t, (image_id, img) in enumerate(zip(job.image_ids, imgs)):
            if image_id not in job.targets:
                continue
            rough = draw_squares((h, w), where[kept[seen[kept, t]], t], side)
            masks[image_id] = self.refine(img, rough)

        table = fremen.parameter_table(model)
        ids = np.flatnonzero(frequent)
        table.insert(0, "place", recs[ref].place)
        table.insert(1, "reference_id", job.image_ids[ref])
        table.insert(2, "feature_id", ids)
        table.insert(3, "x", where[ids, ref, 0])
        table.insert(4, "y", where[ids, ref, 1])
        table["kept"] = periodic
        return MaskResult(masks, table)

    def _reference_index(self, recs: list[ImageRecord]) -> int:
        traversals = [r.traversal for r in recs]
        if self.reference in traversals:
            return traversals.index(self.reference)
        return int(np.argmin(traversals))

    def track(self, imgs: list[np.ndarray], ref: int) -> tuple[np.ndarray, np.ndarray]:
        """Visibility of the reference image's features in every image.

        Returns
        -------
        seen : (n_features, n_images) bool
        where : (n_features, n_images, 2) float
            ``x, y`` of the feature in each image (NaN where not seen).
        """
        h = imgs[0].shape[0]
        detect_mask = None
        if self.keep_top < 1:
            detect_mask = np.zeros(imgs[0].shape[:2], bool)
            detect_mask[: max(1, int(round(h * self.keep_top)))] = True
        feats = [
            detect_features(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), self.detector, self.n_features, detect_mask)
            for img in imgs
        ]
        ref_points, ref_desc = feats[ref]
        n = len(ref_points)
        seen = np.zeros((n, len(imgs)), bool)
        where = np.full((n, len(imgs), 2), np.nan)
        seen[:, ref] = True
        where[:, ref] = ref_points
        norm = cv2.NORM_L2 if self.detector == "sift" else cv2.NORM_HAMMING
        max_dy = scale_length(self.max_dy, imgs[0].shape[1])
        for t, (points, desc) in enumerate(feats):
            if t == ref:
                continue
            found = match_to_reference(ref_points, ref_desc, points, desc, norm, self.ratio, max_dy)
            hit = found >= 0
            seen[hit, t] = True
            where[hit, t] = points[found[hit]]
        return seen, where
