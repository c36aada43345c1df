"""Every aligner on a rendered scene whose shift is known by construction.

A textured canvas wider than the image holds four coloured, textured elliptical landmarks. The map image is the
crop starting at column MARGIN, the query the crop starting at MARGIN - k: a scene point at map column u then
lies at query column u + k, so the true shift x(query) - x(map) is +k.
"""

from dataclasses import replace
from functools import partial

import cv2
import numpy as np
import pytest
from confs import component

from landmarks.align.base import Alignment
from landmarks.align.colour_hist import ColourHistAligner
from landmarks.align.conv import ConvAligner
from landmarks.align.conv_colour import ConvColourAligner
from landmarks.align.fused import FusedAligner
from landmarks.align.mean_colour import MeanColourAligner
from landmarks.align.position import PositionAligner
from landmarks.align.sift import SiftAligner
from landmarks.align.template import TemplateAligner
from landmarks.types.detections import Detections

H, W, MARGIN, K = 160, 320, 40, 12
# Landmarks (centre x in map columns, centre y, radii, RGB): distinct colours, rows and grey levels.
OBJECTS = [
    (50, 40, 18, 14, (200, 40, 40)),
    (120, 110, 22, 16, (40, 200, 40)),
    (200, 55, 16, 20, (40, 40, 200)),
    (270, 100, 20, 15, (220, 220, 40)),
]


def smooth_noise(rng, shape, sigma):
    """Noise blurred with ``sigma`` and stretched to [0, 1]: texture with structure at that scale."""
    n = cv2.GaussianBlur(rng.random(shape).astype(np.float32), (0, 0), sigma)
    return (n - n.min()) / (n.max() - n.min())


def render_canvas(scale=1, seed=0):
    """(canvas RGB uint8, per-landmark canvas masks) at ``scale`` times the 320 px geometry."""
    rng = np.random.default_rng(seed)
    h, w = H * scale, (W + 2 * MARGIN) * scale
    texture = 0.6 * smooth_noise(rng, (h, w, 3), 1.5 * scale) + 0.4 * smooth_noise(rng, (h, w, 3), 5.0 * scale)
    canvas = 40 + 175 * texture
    yy, xx = np.mgrid[0:h, 0:w]
    masks = []
    for cx, cy, rx, ry, colour in OBJECTS:
        cx, cy, rx, ry = (MARGIN + cx) * scale, cy * scale, rx * scale, ry * scale
        m = ((xx - cx) / rx) ** 2 + ((yy - cy) / ry) ** 2 <= 1.0
        inner = 0.75 + 0.5 * smooth_noise(rng, (h, w), 1.0 * scale)[..., None]  # texture for SIFT/templates
        canvas[m] = np.clip(np.array(colour, np.float32) * inner[m], 0, 255)
        masks.append(m)
    return canvas.astype(np.uint8), np.array(masks)


def make_pair(k=K, scale=1, keep_map=None, keep_query=None, seed=0):
    """(map_img, query_img, map_det, query_det) with true shift +k (at ``scale`` x 320 px: shift k * scale).

    keep_map/keep_query: indices of the landmarks detected in each image (default all).
    """
    canvas, masks = render_canvas(scale, seed)
    m0, q0, width = MARGIN * scale, (MARGIN - k) * scale, W * scale
    map_img, query_img = canvas[:, m0 : m0 + width].copy(), canvas[:, q0 : q0 + width].copy()
    # Sensor noise on the query, so the two images are not identical pixel for pixel.
    noise = np.random.default_rng(seed + 1).normal(0, 3, query_img.shape)
    query_img = np.clip(query_img + noise, 0, 255).astype(np.uint8)
    keep_map = range(len(OBJECTS)) if keep_map is None else keep_map
    keep_query = range(len(OBJECTS)) if keep_query is None else keep_query
    map_det = Detections.from_masks(masks[list(keep_map), :, m0 : m0 + width])
    query_det = Detections.from_masks(masks[list(keep_query), :, q0 : q0 + width])
    return map_img, query_img, map_det, query_det


# Pixel parameters are stated at the scene's own width.
REF = dict(reference_width=W)


def sift() -> SiftAligner:
    """The baseline, as conf/aligner/sift.yaml sets it (SIFT's settings live only there and in sift_study.yaml;
    their reference width is rectify's, 320 = W)."""
    return component("aligner", "sift")


LANDMARK_ALIGNERS = {
    "template": partial(TemplateAligner, **REF),
    "conv": partial(ConvAligner, **REF),
    "conv_colour": partial(ConvColourAligner, **REF),
    "sift_masked": partial(component, "aligner", "sift_masked"),
    "position": partial(PositionAligner, **REF),
    "mean_colour": partial(MeanColourAligner, **REF),
    "mean_colour_ratio": partial(MeanColourAligner, matcher="ratio", **REF),
    "colour_hist": partial(ColourHistAligner, **REF),
    "colour_hist_chi2": partial(ColourHistAligner, distance="chi2", **REF),
    "fused_position": lambda: FusedAligner(PositionAligner(**REF), fine=sift(), **REF),
    "steered": partial(component, "aligner", "steered"),
}
ALL_ALIGNERS = {"sift": sift, "sift_study": partial(component, "aligner", "sift_study"), **LANDMARK_ALIGNERS}


@pytest.mark.parametrize("k", [K, -K])
@pytest.mark.parametrize("name", ALL_ALIGNERS)
def test_recovers_known_shift(name, k):
    aligner = ALL_ALIGNERS[name]()
    map_img, query_img, map_det, query_det = make_pair(k)
    if not aligner.uses_detections:
        map_det = query_det = None
    result = aligner(map_img, query_img, map_det, query_det)
    assert result.ok and result.votes >= 1
    assert result.shift_px == pytest.approx(k, abs=1.0)


@pytest.mark.parametrize("name", ["sift", "template", "conv", "conv_colour", "position", "mean_colour"])
def test_pixel_parameters_scale_with_width(name):
    # At 640 px wide the same scene shifts by 2k, and every pixel parameter doubles with it.
    map_img, query_img, map_det, query_det = make_pair(K, scale=2)
    result = ALL_ALIGNERS[name]()(map_img, query_img, map_det, query_det)
    assert result.ok and result.shift_px == pytest.approx(2 * K, abs=2.0)


# Fused and steered fall back to SIFT without detections instead (tested below and in test_align_steered).
@pytest.mark.parametrize("name", [n for n in LANDMARK_ALIGNERS if not n.startswith(("fused", "steered"))])
def test_no_detections_is_undecided(name):
    aligner = LANDMARK_ALIGNERS[name]()
    map_img, query_img, map_det, query_det = make_pair()
    empty = Detections.empty(H, W)
    cases = [(map_det, empty), (empty, empty), (None, None)]
    if name != "template":  # template matching searches the whole map image: it needs only query detections
        cases.append((empty, query_det))
    for md, qd in cases:
        assert aligner(map_img, query_img, md, qd) == Alignment.undecided()


@pytest.mark.parametrize("name", LANDMARK_ALIGNERS)
def test_one_detection_each(name):
    map_img, query_img, map_det, query_det = make_pair(K, keep_map=[0], keep_query=[0])
    result = LANDMARK_ALIGNERS[name]()(map_img, query_img, map_det, query_det)
    # One landmark seen in both images is enough for all of them (masked SIFT: its texture has keypoints).
    assert result.ok and result.shift_px == pytest.approx(K, abs=1.0)


@pytest.mark.parametrize("name", LANDMARK_ALIGNERS)
def test_mismatched_detection_counts(name):
    # The query misses landmark 1 and the map misses landmark 3: the other two still agree on the shift.
    map_img, query_img, map_det, query_det = make_pair(-K, keep_map=[0, 1, 2], keep_query=[0, 2, 3])
    result = LANDMARK_ALIGNERS[name]()(map_img, query_img, map_det, query_det)
    assert result.ok and result.shift_px == pytest.approx(-K, abs=1.0)


def box_detections(boxes, height=H, width=W):
    """Detections whose masks are the given (x0, y0, x1, y1) rectangles."""
    masks = np.zeros((len(boxes), height, width), bool)
    for m, (x0, y0, x1, y1) in zip(masks, boxes):
        m[y0:y1, x0:x1] = True
    return Detections.from_masks(masks)


def test_position_vertical_limit_changes_the_assignment():
    blank = np.zeros((H, W, 3), np.uint8)
    # Map landmark centred at (100, 20). Query: one at (100, 70), the Euclidean-nearest (50 px) but 50 px lower,
    # and one at (160, 22), 60 px away but at the same height. The limit forbids the first pairing.
    map_det = box_detections([(95, 15, 105, 25)])
    query_det = box_detections([(95, 65, 105, 75), (155, 17, 165, 27)])
    assert PositionAligner(**REF)(blank, blank, map_det, query_det).shift_px == pytest.approx(60.0)
    assert PositionAligner(max_dy_px=1000, **REF)(blank, blank, map_det, query_det).shift_px == pytest.approx(0.0)
    # Only the too-low candidate: nothing may be paired.
    only_low = box_detections([(95, 65, 105, 75)])
    assert PositionAligner(**REF)(blank, blank, map_det, only_low) == Alignment.undecided()
    # At 640 px wide the limit is 60 px: a 50 px (at 640) vertical difference is then allowed.
    big = np.zeros((2 * H, 2 * W, 3), np.uint8)
    map_big = box_detections([(190, 30, 210, 50)], 2 * H, 2 * W)
    low_big = box_detections([(190, 80, 210, 100)], 2 * H, 2 * W)
    assert PositionAligner(**REF)(big, big, map_big, low_big).ok


def test_position_prefers_more_pairs_over_forbidden_ones():
    blank = np.zeros((H, W, 3), np.uint8)
    # Two map and two query landmarks; the only assignment without a forbidden pair is the crossed one.
    map_det = box_detections([(10, 10, 20, 20), (10, 100, 20, 110)])
    query_det = box_detections([(40, 100, 50, 110), (40, 10, 50, 20)])
    result = PositionAligner(**REF)(blank, blank, map_det, query_det)
    assert result == Alignment(30.0, 2, True)


def test_sift_undecided_without_texture():
    flat = np.full((H, W, 3), 128, np.uint8)
    assert sift()(flat, flat, None, None) == Alignment.undecided()
    map_img, _, map_det, _ = make_pair()
    assert sift()(map_img, flat, None, None) == Alignment.undecided()


def test_sift_rejects_unknown_options():
    with pytest.raises(ValueError):
        replace(sift(), matcher="best")
    with pytest.raises(ValueError):
        replace(sift(), vertical="ignore")


class FixedAligner:
    """A stand-in coarse aligner that always answers ``result``."""

    uses_detections = True

    def __init__(self, result):
        self.result = result

    def __call__(self, map_img, query_img, map_det, query_det):
        return self.result


def test_fused_refines_a_coarse_shift():
    map_img, query_img, map_det, query_det = make_pair(K)
    fused = FusedAligner(FixedAligner(Alignment(K + 8.0, 2, True)), fine=sift(), **REF)
    result = fused(map_img, query_img, map_det, query_det)
    assert result.ok and result.votes >= 3 and result.shift_px == pytest.approx(K, abs=1.0)


def test_fused_window_excludes_the_true_shift_keeps_coarse():
    # Coarse shift 60 px off with a 10 px window: SIFT finds (almost) nothing there, so the coarse shift stays.
    map_img, query_img, map_det, query_det = make_pair(K)
    coarse = Alignment(K + 60.0, 2, True)
    fused = FusedAligner(FixedAligner(coarse), fine=sift(), window_px=10, min_votes=10, **REF)
    assert fused(map_img, query_img, map_det, query_det) == coarse


def test_fused_falls_back_to_sift_when_coarse_is_undecided():
    map_img, query_img, map_det, query_det = make_pair(-K)
    fused = FusedAligner(FixedAligner(Alignment.undecided()), fine=sift(), **REF)
    assert fused(map_img, query_img, map_det, query_det) == sift()(map_img, query_img, None, None)
