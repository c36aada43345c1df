"""The failure viewer: the pairs behind a number, map and query side by side with the true and estimated shift.

Pure functions on arrays: :func:`pick_pairs` chooses which pairs to show (the largest errors and a sample of typical
ones), :func:`pair_panel` draws one pair, :func:`stack_panels` puts panels under each other. Images are uint8 RGB
at the evaluation width; shifts follow the project's sign, ``x(query) - x(map)``.

How a panel reads: a white line marks a reference column ``u0`` (the image centre) on the map image; on the query
image a green line marks where that column truly is (``u0 + gt``) and a red one where the aligner put it
(``u0 + estimate``); the strip under the query repeats both as arrows from ``u0``, so shifts beyond the image edge
still show. Detections are outlined in their instance colours.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from landmarks.viz.gallery import instance_colours

TRUE_COLOUR = (40, 200, 40)
ESTIMATE_COLOUR = (230, 40, 40)
REFERENCE_COLOUR = (255, 255, 255)
_LINE_H, _STRIP_H, _GAP = 14, 16, 4


def pick_pairs(errors, n_largest: int = 4, n_typical: int = 4, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Row indices of the ``n_largest`` largest errors (largest first) and of ``n_typical`` typical pairs.

    Typical: a deterministic sample (``seed``) of the pairs between the error quartiles, not among the largest,
    ordered by error. Errors that are NaN (no ground truth) give no largest pairs and a sample of all pairs in
    their order.
    """
    e = np.asarray(errors, dtype=float).reshape(-1)
    rng = np.random.default_rng(seed)
    if e.size == 0:
        return np.zeros(0, int), np.zeros(0, int)
    if np.isnan(e).all():
        pick = rng.choice(e.size, size=min(n_typical, e.size), replace=False)
        return np.zeros(0, int), np.sort(pick)
    order = np.argsort(-np.nan_to_num(e, nan=-np.inf), kind="stable")
    largest = order[:min(n_largest, e.size)]
    rest = np.setdiff1d(np.arange(e.size), largest)
    if rest.size == 0:
        return largest, np.zeros(0, int)
    lo, hi = np.quantile(e[rest], [0.25, 0.75])
    middle = rest[(e[rest] >= lo) & (e[rest] <= hi)]
    pool = middle if middle.size >= min(n_typical, rest.size) else rest
    pick = rng.choice(pool, size=min(n_typical, pool.size), replace=False)
    return largest, pick[np.argsort(e[pick], kind="stable")]


def _outline(image: np.ndarray, masks: np.ndarray | None) -> np.ndarray:
    out = image.copy()
    if masks is None or len(masks) == 0:
        return out
    for m, c in zip(masks, instance_colours(len(masks))):
        contours, _ = cv2.findContours(np.ascontiguousarray(m, np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, tuple(int(v) for v in c), 1)
    return out


def _vline(img: np.ndarray, x: float, colour, thickness: int = 1) -> None:
    xi = int(round(x))
    if 0 <= xi < img.shape[1]:
        cv2.line(img, (xi, 0), (xi, img.shape[0] - 1), colour, thickness, cv2.LINE_8)


def _arrow(strip: np.ndarray, x0: float, x1: float, y: int, colour) -> None:
    w = strip.shape[1]
    a, b = int(round(np.clip(x0, 0, w - 1))), int(round(np.clip(x1, 0, w - 1)))
    if a == b:
        cv2.circle(strip, (a, y), 2, colour, -1, cv2.LINE_AA)
    else:
        cv2.arrowedLine(strip, (a, y), (b, y), colour, 1, cv2.LINE_AA, tipLength=min(0.5, 6 / abs(b - a)))


def _text(img: np.ndarray, text: str, x: int, y: int, colour=(255, 255, 255), scale: float = 0.38) -> None:
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)


def pair_panel(map_img: np.ndarray, query_img: np.ndarray, *, gt_px: float, estimate_px: float,
               map_masks: np.ndarray | None = None, query_masks: np.ndarray | None = None,
               caption: str = "") -> np.ndarray:
    """One pair as an RGB image: caption strip, ``map | query`` side by side at their size, shift strip below.

    ``gt_px`` may be NaN (no ground truth): only the estimate is drawn. ``map_masks``/``query_masks``: (N, H, W)
    bool detections, outlined.
    """
    h, w = map_img.shape[:2]
    if query_img.shape[:2] != (h, w):
        raise ValueError(f"map is {w}x{h}, query {query_img.shape[1]}x{query_img.shape[0]}: pairs share a size")
    u0 = w / 2.0
    left, right = _outline(map_img, map_masks), _outline(query_img, query_masks)
    _vline(left, u0, REFERENCE_COLOUR)
    has_gt = gt_px is not None and math.isfinite(gt_px)
    if has_gt:
        _vline(right, u0 + gt_px, TRUE_COLOUR, 2)
    _vline(right, u0 + estimate_px, ESTIMATE_COLOUR, 1)
    lines = _wrap(caption, 2 * w + _GAP - 6)
    top = _LINE_H * len(lines) + 4
    canvas = np.full((top + h + _STRIP_H, 2 * w + _GAP, 3), 24, np.uint8)
    canvas[top:top + h, :w] = left
    canvas[top:top + h, w + _GAP:] = right
    for n, line in enumerate(lines):
        _text(canvas, line, 3, _LINE_H * (n + 1) - 1)
    strip = canvas[top + h:, w + _GAP:]
    if has_gt:
        _arrow(strip, u0, u0 + gt_px, 4, TRUE_COLOUR)
    _arrow(strip, u0, u0 + estimate_px, 11, ESTIMATE_COLOUR)
    legend = canvas[top + h:, :w]
    _text(legend, "reference", 3, 12, REFERENCE_COLOUR, scale=0.33)
    _text(legend, "true", 62, 12, TRUE_COLOUR, scale=0.33)
    _text(legend, "estimate", 92, 12, ESTIMATE_COLOUR, scale=0.33)
    return canvas


def _wrap(text: str, width_px: int, scale: float = 0.38) -> list[str]:
    """Split ``text`` at double spaces into lines that fit ``width_px`` in the caption font."""
    lines: list[str] = []
    for part in [p for p in text.split("  ") if p]:
        candidate = f"{lines[-1]}  {part}" if lines else part
        if lines and cv2.getTextSize(candidate, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0] <= width_px:
            lines[-1] = candidate
        else:
            lines.append(part)
    return lines or [""]


def pair_caption(pair_id, map_id: str, query_id: str, gt_px: float, estimate_px: float) -> str:
    """``pair 12  p003_t000 | p003_t004  true +5.2  est -40.1  error 45.3 px`` (no true/error without gt)."""
    text = f"pair {pair_id}  {map_id} | {query_id}  "
    if gt_px is not None and math.isfinite(gt_px):
        return text + f"true {gt_px:+.1f}  est {estimate_px:+.1f}  error {abs(estimate_px - gt_px):.1f} px"
    return text + f"est {estimate_px:+.1f} px (no ground truth)"


def stack_panels(panels: list[np.ndarray], gap: int = 6, background: int = 255) -> np.ndarray:
    """Panels of equal width under each other, ``gap`` px apart."""
    if not panels:
        return np.full((1, 1, 3), background, np.uint8)
    w = max(p.shape[1] for p in panels)
    out = np.full((sum(p.shape[0] for p in panels) + gap * (len(panels) - 1), w, 3), background, np.uint8)
    y = 0
    for p in panels:
        out[y:y + p.shape[0], :p.shape[1]] = p
        y += p.shape[0] + gap
    return out
