"""The SIFT baseline (BearNav-style): SIFT keypoints, descriptor matching, a vertical limit, histogram voting.

The pieces are public functions so that the masked variant (``sift_masked``), the fused aligner (``fused``) and
the landmark-steered one (``steered``) run exactly the same extraction, matching and voting:

    sift_features(img, mask)               -> SiftFeatures (keypoint positions, descriptors)
    match_feature_pairs(map_f, query_f, ...) -> (query_idx, map_idx) of the accepted matches
    match_features(map_f, query_f, ...)    -> dx of the accepted matches, x(query) - x(map)
    histogram_vote(dx, ...)                -> shift, votes                     (landmarks.align.voting)

Matchers (``matcher=``, see ``landmarks.align.matching``): ``"nn"`` plain nearest neighbour, ``"mutual"``
cross-check (OpenCV's ``crossCheck``), ``"ratio"`` Lowe's ratio test.

The vertical limit ``max_dy_px`` (the robot drives on locally planar ground, so a true match moves mostly
sideways) is applied either after matching (``vertical="filter"``: drop matches with a larger vertical difference,
the study's rule) or during it (``vertical="guided"``: a query descriptor is only compared with map descriptors
within the limit, so a true match is not lost to a look-alike elsewhere in the image, and the ratio/mutual tests
only compete among plausible candidates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import cv2
import numpy as np

from landmarks.align.base import Alignment, TeachRepeat
from landmarks.align.features.base import Features
from landmarks.align.matching import check_matcher, match_in_band
from landmarks.align.regions import gray, scale
from landmarks.align.voting import histogram_vote
from landmarks.types.detections import Detections

VERTICAL_MODES = ("filter", "guided")


@dataclass(frozen=True, kw_only=True)
class SiftParams:
    """How keypoints are extracted; no defaults: the settings are conf's (conf/aligner/sift.yaml, the tuned
    baseline, and conf/aligner/sift_study.yaml, the study's), through ``SiftAligner``.

    keypoints_per_kpx: keypoint budget per thousand pixels of the image (0: no budget): at most
        ``ceil(keypoints_per_kpx * H * W / 1000)`` keypoints, those of the strongest response kept (OpenCV's
        ``nfeatures``, applied before descriptors are computed). A budget per area keeps the work per pixel, and
        the memory of matching, bounded whatever the image size (13 per kpx is about 500 keypoints at 320 x 120).
    contrast_threshold, edge_threshold, sigma, n_octave_layers: ``cv2.SIFT_create`` arguments.
    upsample: scale the image by this factor before extraction (keypoint positions are scaled back).
    clahe_clip: CLAHE clip limit applied to the grayscale image before extraction (0: off); evens out
        illumination between visits.
    root_sift: RootSIFT descriptors (L1-normalise, square root), whose Euclidean distance is the Hellinger
        kernel and is less dominated by a few large gradient bins.
    """

    keypoints_per_kpx: float
    contrast_threshold: float
    edge_threshold: float
    sigma: float
    n_octave_layers: int
    upsample: float
    clahe_clip: float
    root_sift: bool


SiftFeatures = Features
"""SIFT's keypoints: xy (N, 2) float32 positions (x, y) in pixels of the input image, desc (N, 128) float32 (the
feature backends' ``Features``)."""


def sift_features(img: np.ndarray, mask: np.ndarray | None, params: SiftParams) -> SiftFeatures:
    """SIFT keypoints and descriptors of an H x W x 3 RGB (or H x W gray) uint8 image.

    mask: optional H x W bool; keypoints are only detected where it is True (their descriptors still see the
    neighbourhood). An empty mask gives no features.
    """
    g = gray(img)
    if params.clahe_clip > 0:
        g = cv2.createCLAHE(clipLimit=params.clahe_clip, tileGridSize=(8, 8)).apply(g)
    mask8 = None
    if mask is not None:
        mask8 = np.ascontiguousarray(mask, dtype=np.uint8)
        if not mask8.any():
            return SiftFeatures(np.zeros((0, 2), np.float32), np.zeros((0, 128), np.float32))
    if params.upsample != 1.0:
        h, w = g.shape
        size = (int(round(w * params.upsample)), int(round(h * params.upsample)))
        g = cv2.resize(g, size, interpolation=cv2.INTER_LINEAR)
        if mask8 is not None:
            mask8 = cv2.resize(mask8, size, interpolation=cv2.INTER_NEAREST)
    if params.keypoints_per_kpx < 0:
        raise ValueError(f"keypoints_per_kpx must be >= 0, got {params.keypoints_per_kpx}")
    budget = math.ceil(params.keypoints_per_kpx * img.shape[0] * img.shape[1] / 1000.0)
    # Created per call: cheap, and it keeps aligners free of unpicklable OpenCV state (parallel launchers).
    sift = cv2.SIFT_create(
        nfeatures=budget,
        nOctaveLayers=params.n_octave_layers,
        contrastThreshold=params.contrast_threshold,
        edgeThreshold=params.edge_threshold,
        sigma=params.sigma,
    )
    keypoints, desc = sift.detectAndCompute(g, mask8)
    if desc is None or len(keypoints) == 0:
        return SiftFeatures(np.zeros((0, 2), np.float32), np.zeros((0, 128), np.float32))
    xy = cv2.KeyPoint_convert(keypoints).reshape(-1, 2) / np.float32(params.upsample)  # float32 (N, 2)
    desc = desc.astype(np.float32)
    if params.root_sift:
        desc /= np.maximum(desc.sum(axis=1, keepdims=True), 1e-7)
        desc = np.sqrt(desc)
    return SiftFeatures(xy, desc)


def match_feature_pairs(
    map_f: SiftFeatures,
    query_f: SiftFeatures,
    matcher: str,
    ratio: float,
    max_dy: float | None,
    vertical: str,
) -> tuple[np.ndarray, np.ndarray]:
    """The accepted matches between two feature sets, as ``(query_idx, map_idx)`` int arrays of equal length.

    matcher/ratio: the matching rule (``landmarks.align.matching``), on Euclidean descriptor distances.
    max_dy: vertical limit in pixels of these images (None: no limit), applied as ``vertical`` says.
    """
    check_matcher(matcher)
    if vertical not in VERTICAL_MODES:
        raise ValueError(f"vertical must be one of {VERTICAL_MODES}, got {vertical!r}")
    if len(map_f) == 0 or len(query_f) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    guided = vertical == "guided"
    qi, mi = match_in_band(map_f.xy, map_f.desc, query_f.xy, query_f.desc, matcher, ratio, max_dy if guided else None)
    if max_dy is not None and not guided:
        ok = np.abs(query_f.xy[qi, 1] - map_f.xy[mi, 1]) <= max_dy
        qi, mi = qi[ok], mi[ok]
    return qi, mi


def match_features(
    map_f: SiftFeatures,
    query_f: SiftFeatures,
    matcher: str,
    ratio: float,
    max_dy: float | None,
    vertical: str,
) -> np.ndarray:
    """Horizontal differences ``x(query) - x(map)`` of the accepted matches (``match_feature_pairs``): a (K,)
    float64 array, empty when there is nothing to match."""
    qi, mi = match_feature_pairs(map_f, query_f, matcher, ratio, max_dy, vertical)
    return query_f.xy[qi, 0].astype(np.float64) - map_f.xy[mi, 0]


class FeatureMatchVote(TeachRepeat):
    """What every local-feature aligner does after extraction (``self.features(img, mask)``): the matching rules
    (``matcher``, ``ratio``, ``max_dy_px``, ``vertical``), the histogram vote (``bin_px``, ``window_px``,
    ``min_votes``), pixel parameters at ``reference_width``, and the teach / repeat split. ``SiftAligner`` and
    ``landmarks.align.local_features.LocalFeatureAligner`` share it; the landmark aligners that mask or steer local
    features (fused, steered, masked_features) call its methods on their ``fine`` aligner."""

    def check_rules(self) -> None:
        check_matcher(self.matcher)
        if self.vertical not in VERTICAL_MODES:
            raise ValueError(f"vertical must be one of {VERTICAL_MODES}, got {self.vertical!r}")

    def match_pairs(self, map_f: SiftFeatures, query_f: SiftFeatures, width: int) -> tuple[np.ndarray, np.ndarray]:
        """``(query_idx, map_idx)`` of this aligner's accepted matches between two feature sets of images ``width``
        pixels wide."""
        max_dy = None if self.max_dy_px is None else self.max_dy_px * scale(width, self.reference_width)
        return match_feature_pairs(map_f, query_f, self.matcher, self.ratio, max_dy, self.vertical)

    def match(self, map_f: SiftFeatures, query_f: SiftFeatures, width: int) -> np.ndarray:
        """dx of this aligner's accepted matches between two feature sets of images ``width`` pixels wide."""
        qi, mi = self.match_pairs(map_f, query_f, width)
        return query_f.xy[qi, 0].astype(np.float64) - map_f.xy[mi, 0]

    def vote(self, dx: np.ndarray, width: int, weights: np.ndarray | None = None) -> Alignment:
        """Histogram voting over dx (each vote weighted where ``weights`` are given) with this aligner's window;
        undecided below ``min_votes`` matches in the winning window."""
        s = scale(width, self.reference_width)
        shift, votes = histogram_vote(dx, self.bin_px * s, self.window_px * s, weights)
        if votes == 0 or votes < self.min_votes:
            return Alignment.undecided()
        return Alignment(shift, votes, True)

    def teach(self, map_img: np.ndarray, map_det: Detections | None = None) -> SiftFeatures:
        """The map image's features, computed once at teach time."""
        return self.features(map_img)

    def repeat(self, taught: SiftFeatures, query_img: np.ndarray, query_det: Detections | None = None) -> Alignment:
        """Align a query image with a map image whose features ``teach`` computed."""
        width = query_img.shape[1]
        return self.vote(self.match(taught, self.features(query_img), width), width)


@dataclass(frozen=True, kw_only=True)
class SiftAligner(FeatureMatchVote):
    """SIFT baseline: ``aligner(map_img, query_img, None, None) -> Alignment``; detections are ignored.

    Pixel parameters (``max_dy_px``, ``bin_px``, ``window_px``) are given at ``reference_width`` and scale with
    the images' width. ``min_votes``: fewer votes in the winning window than this -> undecided.
    The extraction fields are ``SiftParams``'s; see the module docstring for ``matcher``/``vertical``. No
    defaults: the settings are conf's, the tuned baseline (conf/aligner/sift.yaml) and the study's
    (conf/aligner/sift_study.yaml).
    """

    uses_detections = False

    matcher: str
    ratio: float
    max_dy_px: float | None
    vertical: str
    bin_px: float
    window_px: float
    min_votes: int
    reference_width: int
    keypoints_per_kpx: float
    contrast_threshold: float
    edge_threshold: float
    sigma: float
    n_octave_layers: int
    upsample: float
    clahe_clip: float
    root_sift: bool
    params: SiftParams = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.check_rules()
        # The feature fields are SiftParams' own (flat in conf/aligner/sift.yaml); one object for extraction.
        params = SiftParams(**{f.name: getattr(self, f.name) for f in fields(SiftParams)})
        object.__setattr__(self, "params", params)

    def features(self, img: np.ndarray, mask: np.ndarray | None = None) -> SiftFeatures:
        """This aligner's keypoints of ``img`` (only inside ``mask`` where given)."""
        return sift_features(img, mask, self.params)
