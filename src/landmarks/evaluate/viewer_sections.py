"""Report section: the failure viewer (the pairs with the largest errors and typical ones, per representative).

Each combination shown gets ``<figures>/failures/<combination>-largest.png`` and ``-typical.png`` (map | query at
the evaluation width, true shift green, estimate red, detections outlined; drawn by :mod:`landmarks.evaluate.viewer`),
embedded in report.html like every figure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from landmarks.data.imageio import encode_png
from landmarks.evaluate.settings import ViewerSettings
from landmarks.evaluate.viewer import pair_caption, pair_panel, pick_pairs, stack_panels

if TYPE_CHECKING:
    from landmarks.artifacts.rectified import Rectified

FAILURES = "failures"  # the viewer's folder inside the figures folder (rewritten whole by each report)

# A method's detections (fold -> image id -> (Detections, seconds)), or None for a method without any.
DetectionsOf = Callable[[str], Mapping | None]


def _panels(frame: pd.DataFrame, rows, rect: Rectified, detections, images: dict) -> list[np.ndarray]:
    panels = []
    for i in rows:
        r = frame.iloc[int(i)]
        sides = []
        for image_id in (r["map_image"], r["query_image"]):
            if image_id not in images:
                images[image_id] = rect.eval_image(image_id)
            masks = None
            if detections is not None:
                masks = detections[int(r["fold"])][image_id][0].masks
            sides.append((images[image_id], masks))
        gt = float(r["gt_px"])
        panels.append(pair_panel(sides[0][0], sides[1][0], gt_px=gt, estimate_px=float(r["estimate_px"]),
                                 map_masks=sides[0][1], query_masks=sides[1][1],
                                 caption=pair_caption(int(r["pair_id"]), r["map_image"], r["query_image"], gt,
                                                      float(r["estimate_px"]))))
    return panels


def failure_sections(rect: Rectified, frames: Mapping[str, pd.DataFrame], combinations: list[str],
                     viewer: ViewerSettings, detections_of: DetectionsOf, figures_dir: str,
                     figures: dict) -> list[str]:
    """Markdown lines of the viewer for ``combinations`` (alignment ``frames`` of one seed, the ``rect`` reader's
    images and ground truth); adds its PNGs to ``figures`` (key: path under the dataset folder, inside
    ``<figures_dir>/failures/``)."""
    width = int(rect.meta["eval_width"])
    if rect.meta.get("has_ground_truth", True):
        intro = (f"Per representative: the {viewer.largest} pairs with the largest errors and {viewer.typical} "
                 f"typical pairs (sampled between the error quartiles), map | query at {width} px wide. White: a "
                 "reference column of the map image; green: where it truly is in the query (ground truth); red: "
                 "where the aligner put it. Detections are outlined.")
    else:
        intro = (f"No ground truth, so no errors: a sample of {viewer.typical} pairs per combination shown, map | "
                 f"query at {width} px wide. White: a reference column of the map image; red: where the aligner put "
                 "it in the query. Detections are outlined.")
    lines = ["## Failure viewer", "", intro, ""]
    images: dict[str, np.ndarray] = {}
    for combo in combinations:
        frame = frames[combo].reset_index(drop=True)
        # The ground truth of the rectified pairs, never the copy in the alignment CSV (a corrected ground truth).
        frame["gt_px"] = frame["pair_id"].map({p.pair_id: p.gt_px for p in rect.pairs}).astype(float)
        errors = (frame["estimate_px"] - frame["gt_px"]).abs().to_numpy(dtype=float)
        largest, typical = pick_pairs(errors, viewer.largest, viewer.typical, seed=viewer.seed)
        detections = detections_of(combo.split("-", 1)[0])
        lines += [f"### {combo}", ""]
        for kind, rows in (("largest", largest), ("typical", typical)):
            if len(rows) == 0:
                continue
            key = f"{figures_dir}/{FAILURES}/{combo}-{kind}.png"
            figures[key] = encode_png(stack_panels(_panels(frame, rows, rect, detections, images)))
            title = "largest errors" if kind == "largest" else "typical pairs"
            lines += [f"{title}:", "", f"![{combo} {title}]({key})", ""]
    return lines
