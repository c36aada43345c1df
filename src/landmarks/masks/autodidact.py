"""Autodidact: landmark masks from the dominant colour changes between two visits of a place (study, 3.1.1).

For a pixel-aligned pair of images P, Q of one place from different traversals:

1. quantise both grayscale images to C colours and cut the lower part (the ground) away;
2. count colour pairs: the accumulator ``A[i, j] = #{pixels with colour i in P and j in Q}``;
3. read A as an image (clip its top values, blur, normalise to 8 bit) and find bright blobs in it with OpenCV's
   SimpleBlobDetector; each blob is a set of colour pairs, a dominant colour change;
4. back-project each blob: the pixels whose (P, Q) colour pair lies in the blob form a rough mask;
5. refine it (closing + opening, connected components, area filter, GrabCut; ``refine.Refinement``).

A target image is paired with ``partners`` other traversals of its place; its masks from all pairs are merged
by ``refine.deduplicate``.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import cv2
import numpy as np

from landmarks.data.records import ImageRecord
from landmarks.masks.base import MaskJob, MaskResult, by_place, empty_masks, job_images
from landmarks.masks.refine import Refinement, deduplicate


def quantise(gray: np.ndarray, colours: int) -> np.ndarray:
    """Map 8-bit gray levels to ``colours`` equal-width bins: ``level * colours // 256``, as int64."""
    return gray.astype(np.int64) * colours // 256


def accumulator(p: np.ndarray, q: np.ndarray, colours: int) -> np.ndarray:
    """The colour-pair counts ``A[i, j] = #{(k, l): p[k, l] = i and q[k, l] = j}`` of two quantised images.

    Returns a (colours, colours) int64 array; rows index P's colour, columns Q's.
    """
    codes = p.reshape(-1) * colours + q.reshape(-1)
    return np.bincount(codes, minlength=colours * colours).reshape(colours, colours)


def accumulator_image(acc: np.ndarray, clip_percent: float = 1.0, blur_sigma: float = 1.0) -> np.ndarray:
    """The accumulator as an 8-bit image for blob detection.

    The top ``clip_percent`` % of cell values are clipped (the study: for stable detections; otherwise a few
    very large cells take the whole 8-bit range), then the image is blurred with a Gaussian of ``blur_sigma``
    cells and min-max normalised to 0..255. The clip level is the cell value at that percentile (rounded down
    to a cell, so at least the largest cell is clipped). When more than ``100 - clip_percent`` % of the cells
    are empty, the level is taken over the non-empty cells only, since a zero level would erase the accumulator.
    """
    a = acc.astype(np.float32)
    if clip_percent > 0 and a.any():
        level = np.percentile(a, 100 - clip_percent, method="lower")
        if level <= 0:
            level = np.percentile(a[a > 0], 100 - clip_percent, method="lower")
        a = np.minimum(a, level)
    if blur_sigma > 0:
        a = cv2.GaussianBlur(a, (0, 0), blur_sigma)
    return cv2.normalize(a, None, 0, 255, cv2.NORM_MINMAX, dtype=cv2.CV_8U)


def detect_blobs(image: np.ndarray, params: cv2.SimpleBlobDetector_Params) -> np.ndarray:
    """Blobs of an 8-bit image as an (n, 3) float array of ``x, y, radius`` (x = column, y = row)."""
    keypoints = cv2.SimpleBlobDetector_create(params).detect(image)
    return np.array([(k.pt[0], k.pt[1], k.size / 2) for k in keypoints], dtype=np.float64).reshape(-1, 3)


def blob_pairs(blob: np.ndarray, colours: int) -> np.ndarray:
    """The colour pairs a blob covers: a (colours, colours) bool array, True within its radius of its centre.

    The radius is at least half a cell, so a blob always covers its centre cell.
    """
    x, y, r = blob
    rows, cols = np.mgrid[0:colours, 0:colours]
    return (cols - x) ** 2 + (rows - y) ** 2 <= max(r, 0.5) ** 2


def backproject(pairs: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Pixels whose colour pair (p, q) is in ``pairs``: a bool mask of the images' shape."""
    return pairs[p, q]


class AutodidactMasks:
    """Autodidact masks from pairs of images of one place taken in different traversals.

    Pixel parameters are at 640 x 320 and scale with the image (see ``refine.Refinement``).

    Parameters
    ----------
    colours : int
        Gray levels after quantisation (study: 32 or 64; required: conf has one file for each).
    partners : int
        Other traversals each target is paired with.
    pairing : {"nearest", "random"}
        Partner choice: the traversals nearest in time (ties: lower traversal), or a random choice seeded by
        ``(seed, place, traversal)``.
    keep_top : float
        Fraction of the image height, from the top, that is analysed (study: 0.5, the ground is cut away).
    clip_percent : float
        Top percentage of accumulator values clipped (study: 1).
    blur_sigma : float
        Gaussian blur of the accumulator image, in cells (not given in the study).
    min_threshold, max_threshold, threshold_step, min_repeatability : float
        SimpleBlobDetector thresholds (study: max_threshold 250; the rest OpenCV's defaults).
    min_dist_between_blobs : float
        Detections closer than this (cells) are grouped into one blob (OpenCV's default 10, which the study
        implies). In a 32 x 32 accumulator that fuses neighbouring peaks into one blob placed between them,
        which can cover colour pairs no pixel has; 2 - 3 keeps the peaks apart (3 here). Tune per dataset.
    min_inertia_ratio : float
        The only shape filter (study: 0.05).
    blob_color : int or None
        Keep blobs of this colour at their centre; 255 (bright, the default) finds the peaks of the
        accumulator. None turns the colour filter off as the study's "inertia only" wording reads; the
        detector then also reports dark regions enclosed by bright ones.
    refine : Refinement
        Rough mask -> instance masks (study: radius 6.4, min_area 1500; ``max_area_fraction`` is relative to the
        analysed top part).
    dedup_iou : float
        Masks of one target (from several blobs or partners) with at least this IoU are duplicates.
    seed : int
        For ``pairing="random"`` (GrabCut's seed is ``refine.seed``).
    """

    def __init__(
        self,
        refine: Refinement,
        colours: int,
        partners: int = 2,
        pairing: str = "nearest",
        keep_top: float = 0.5,
        clip_percent: float = 1.0,
        blur_sigma: float = 1.0,
        min_threshold: float = 50.0,
        max_threshold: float = 250.0,
        threshold_step: float = 10.0,
        min_repeatability: int = 2,
        min_dist_between_blobs: float = 3.0,
        min_inertia_ratio: float = 0.05,
        blob_color: int | None = 255,
        dedup_iou: float = 0.8,
        seed: int = 0,
    ) -> None:
        if pairing not in ("nearest", "random"):
            raise ValueError(f"AutodidactMasks: pairing must be 'nearest' or 'random', got {pairing!r}")
        if not 2 <= colours <= 256:
            raise ValueError(f"AutodidactMasks: colours must be in 2..256, got {colours}")
        if not 0 <= min_threshold < max_threshold:
            raise ValueError(
                f"AutodidactMasks: need 0 <= min_threshold < max_threshold, got {min_threshold}, {max_threshold}"
            )
        self.colours = colours
        self.partners = partners
        self.pairing = pairing
        self.keep_top = keep_top
        self.clip_percent = clip_percent
        self.blur_sigma = blur_sigma
        self.min_threshold = min_threshold
        self.max_threshold = max_threshold
        self.threshold_step = threshold_step
        self.min_repeatability = min_repeatability
        self.min_dist_between_blobs = min_dist_between_blobs
        self.min_inertia_ratio = min_inertia_ratio
        self.blob_color = blob_color
        self.refine = refine
        self.dedup_iou = dedup_iou
        self.seed = seed

    def plan(self, records: Sequence[ImageRecord]) -> list[MaskJob]:
        """One job per image: ``targets = (image,)``, ``context`` = its partners.

        Places seen in a single traversal give no jobs; their images get no masks (``base.unplanned``).
        """
        jobs = []
        for group in by_place(records).values():
            for r in group:
                others = [o for o in group if o.traversal != r.traversal]
                if others:
                    chosen = self._partners(r, others)
                    jobs.append(MaskJob((r.image_id,), tuple(o.image_id for o in chosen)))
        return jobs

    def _partners(self, r: ImageRecord, others: list[ImageRecord]) -> list[ImageRecord]:
        k = min(self.partners, len(others))
        if self.pairing == "nearest":
            return sorted(others, key=lambda o: (abs(o.time - r.time), o.traversal, o.image_id))[:k]
        rng = np.random.default_rng([self.seed, r.place, r.traversal])
        return [others[i] for i in sorted(rng.choice(len(others), size=k, replace=False))]

    def run(
        self, job: MaskJob, images: Mapping[str, np.ndarray], records: Mapping[str, ImageRecord]
    ) -> MaskResult:
        """Masks of the single target from its pairs with every context image."""
        imgs, h, w = job_images(job, images)
        top = max(1, int(round(h * self.keep_top)))
        allowed = np.zeros((h, w), bool)
        allowed[:top] = True
        target = imgs[0]
        p = quantise(cv2.cvtColor(target, cv2.COLOR_RGB2GRAY)[:top], self.colours)
        found = [empty_masks(h, w)]
        for partner in imgs[1:]:
            q = quantise(cv2.cvtColor(partner, cv2.COLOR_RGB2GRAY)[:top], self.colours)
            for pairs in self.colour_changes(p, q):
                rough = np.zeros((h, w), bool)
                rough[:top] = backproject(pairs, p, q)
                found.append(self.refine(target, rough, allowed))
        # Different blobs or partners can refine to the same object.
        masks = deduplicate(np.concatenate(found), self.dedup_iou)
        return MaskResult({job.targets[0]: masks})

    def colour_changes(self, p: np.ndarray, q: np.ndarray) -> list[np.ndarray]:
        """The dominant colour changes between two quantised images: one (C, C) bool pair set per blob."""
        acc_img = accumulator_image(accumulator(p, q, self.colours), self.clip_percent, self.blur_sigma)
        return [blob_pairs(b, self.colours) for b in detect_blobs(acc_img, self.blob_params())]

    def blob_params(self) -> cv2.SimpleBlobDetector_Params:
        """SimpleBlobDetector settings: thresholds as configured, inertia (and colour) filters only."""
        params = cv2.SimpleBlobDetector_Params()
        params.minThreshold = self.min_threshold
        params.maxThreshold = self.max_threshold
        params.thresholdStep = self.threshold_step
        params.minRepeatability = self.min_repeatability
        params.minDistBetweenBlobs = self.min_dist_between_blobs
        params.filterByArea = False
        params.filterByCircularity = False
        params.filterByConvexity = False
        params.filterByInertia = True
        params.minInertiaRatio = self.min_inertia_ratio
        params.filterByColor = self.blob_color is not None
        params.blobColor = 255 if self.blob_color is None else self.blob_color
        return params
