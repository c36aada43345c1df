"""Template matching (T): each query detection, as a masked template, is searched for in the map image.

A query detection's bounding-box patch, with its instance mask as the template mask (so only the landmark's own
pixels count, not the background around it), is matched by zero-normalised cross-correlation (insensitive to
brightness and contrast changes between visits) against the map image within a band of rows around the
detection (``vertical_slack_px`` above and below: the camera shakes but the ground is locally planar) and within
``max_shift_px`` horizontally. Each detection gives the shift ``x0(query) - x(best match in map)``; the shift of
the pair is their median (too few for histogram voting; the median ignores a minority of wrong detections).
Map detections are not used: the map image is searched whole.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from landmarks.align.base import Alignment
from landmarks.align.regions import DetectionAligner, Regions, gray


def masked_zncc_map(band: np.ndarray, template: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Zero-normalised cross-correlation of a masked template at every position where it fits inside ``band``.

    band: (Hb, Wb) float32; template, mask: (h, w) float32 / bool. Only the template's masked pixels count, and
    their mean and norm are taken over the mask, the band's over the mask's footprint at each position (the
    same as OpenCV's TM_CCOEFF_NORMED with a mask, but built from three unmasked correlations, which OpenCV
    computes by DFT about 50x faster than its masked path). Returns (Hb - h + 1, Wb - w + 1); -inf where the
    band is flat under the mask.
    """
    m = mask.astype(np.float32)
    n = float(m.sum())
    t = (template - template[mask].mean()) * m  # zero mean over the mask, zero outside it
    b = band - band.mean()  # ZNCC ignores the offset; centring keeps the float32 sums accurate
    num = cv2.matchTemplate(b, t, cv2.TM_CCORR)
    s1 = cv2.matchTemplate(b, m, cv2.TM_CCORR)
    s2 = cv2.matchTemplate(b * b, m, cv2.TM_CCORR)
    band_ss = s2 - s1 * s1 / n  # sum of squared deviations of the band under the mask, per position
    template_ss = float((t * t).sum())
    # Below 1e-3 grey levels^2 per pixel a region is flat: no texture to correlate.
    ok = band_ss > 1e-3 * n
    if template_ss <= 1e-3 * n:
        return np.full(num.shape, -np.inf, np.float32)
    return np.where(ok, num / np.sqrt(np.where(ok, band_ss, 1.0) * template_ss), -np.inf)


@dataclass(frozen=True, kw_only=True)
class TemplateAligner(DetectionAligner):
    """T aligner. Pixel parameters at ``reference_width``, scaled with the image width (areas with its square).

    vertical_slack_px: rows searched above and below the detection's box.
    max_shift_px: largest |shift| searched (160: half the reference width).
    min_area_px: detections with fewer mask pixels are skipped (too little texture to match).
    ``votes`` of the result: the number of detections that gave a shift. Needs only the query's detections.
    """

    needs_map_detections = False

    vertical_slack_px: float = 30.0
    max_shift_px: float = 160.0
    min_area_px: float = 20.0

    def detection_shift(
        self, map_gray: np.ndarray, query_gray: np.ndarray, mask: np.ndarray, slack: int, max_shift: int
    ) -> float | None:
        """Shift of one query detection (H x W bool mask) found in the map image; None where none fits."""
        ys, xs = np.nonzero(mask)
        x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
        top, bottom = max(0, y0 - slack), min(map_gray.shape[0], y1 + slack)
        template = query_gray[y0:y1, x0:x1]
        scores = masked_zncc_map(map_gray[top:bottom], template, mask[y0:y1, x0:x1])
        # Column j of the result = template's left edge at map column j, i.e. shift x0 - j.
        shifts = x0 - np.arange(scores.shape[1])
        scores[:, np.abs(shifts) > max_shift] = -np.inf
        if not np.isfinite(scores).any():
            return None
        _, col = np.unravel_index(np.argmax(scores), scores.shape)
        return float(shifts[col])

    def align(
        self, map_img: np.ndarray, query_img: np.ndarray, map_r: Regions | None, query_r: Regions, s: float
    ) -> Alignment:
        slack = int(round(self.vertical_slack_px * s))
        max_shift = int(round(self.max_shift_px * s))
        map_gray = gray(map_img).astype(np.float32)
        query_gray = gray(query_img).astype(np.float32)
        shifts = [
            self.detection_shift(map_gray, query_gray, m, slack, max_shift)
            for m in query_r.masks
            if m.sum() >= self.min_area_px * s * s
        ]
        shifts = [v for v in shifts if v is not None]
        if not shifts:
            return Alignment.undecided()
        return Alignment(float(np.median(shifts)), len(shifts), True)
