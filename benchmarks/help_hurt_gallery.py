"""Where a landmark combination helps and where it hurts, against SIFT on the same pairs: two galleries.

    python -m benchmarks.help_hurt_gallery results/synthetic autodidact64-steered \
        [--condition night-day] [--seed 0] [-n 4] [--out figures_dir]

Ranks the pairs (of one condition label, or all) by SIFT's error minus the combination's and draws the ``n`` pairs
where the combination gains most (``<combination>-helps.png``) and the ``n`` where it loses most
(``<combination>-hurts.png``): map | query at the evaluation width with the combination's detections outlined, the
true shift in green, the combination's estimate in red; the caption adds SIFT's estimate and error. Prints the
pairs and where the files went (default: ``<results>/figures/versus_sift/``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import pandas as pd

from landmarks.artifacts.detections import load_detections
from landmarks.artifacts.rectified import Rectified
from landmarks.evaluate.viewer import pair_caption, pair_panel, stack_panels

BASELINE = "none-sift"


def panels(rows: pd.DataFrame, rect: Rectified, detections) -> list:
    out = []
    for _, r in rows.iterrows():
        images = [rect.eval_image(i) for i in (r.map_image, r.query_image)]
        masks = [detections[int(r.fold)][i][0].masks if detections else None for i in (r.map_image, r.query_image)]
        caption = (pair_caption(int(r.pair_id), r.map_image, r.query_image, float(r.gt_px), float(r.estimate_px))
                   + f"  SIFT est {r.sift_estimate:+.1f} error {r.sift_error:.1f} px")
        out.append(pair_panel(images[0], images[1], gt_px=float(r.gt_px), estimate_px=float(r.estimate_px),
                              map_masks=masks[0], query_masks=masks[1], caption=caption))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a dataset's results folder, e.g. results/synthetic")
    parser.add_argument("combination", help="<method>-<aligner>, e.g. autodidact64-steered")
    parser.add_argument("--condition", default="all", help="a pair condition label (pairs.csv), or all")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-n", type=int, default=4, help="pairs per gallery")
    parser.add_argument("--out", type=Path, help="default: <results>/figures/versus_sift")
    args = parser.parse_args()
    rect = Rectified.open(args.results / "rectified")
    method = args.combination.split("-", 1)[0]
    frame = pd.read_csv(args.results / f"seeds/{args.seed}/alignment/{args.combination}.csv",
                        dtype={"map_image": str, "query_image": str})
    sift = pd.read_csv(args.results / "alignment" / f"{BASELINE}.csv")[["pair_id", "estimate_px", "error_px"]]
    frame = frame.merge(sift.rename(columns={"estimate_px": "sift_estimate", "error_px": "sift_error"}), on="pair_id")
    conditions = pd.read_csv(args.results / "rectified/pairs.csv")[["pair_id", "condition"]]
    frame = frame.merge(conditions, on="pair_id")
    if args.condition != "all":
        frame = frame[frame.condition == args.condition]
    frame = frame.assign(gain=frame.sift_error - frame.error_px).sort_values("gain")
    folder = args.results / f"seeds/{args.seed}/detections/{method}"
    detections = load_detections(folder, rect) if folder.is_dir() else None
    out = args.out or args.results / "figures/versus_sift"
    out.mkdir(parents=True, exist_ok=True)
    for name, rows in (("helps", frame.tail(args.n)[::-1]), ("hurts", frame.head(args.n))):
        path = out / f"{args.combination}-{args.condition}-{name}.png"
        cv2.imwrite(str(path), cv2.cvtColor(stack_panels(panels(rows, rect, detections)), cv2.COLOR_RGB2BGR))
        gains = ", ".join(f"pair {int(r.pair_id)} {r.gain:+.1f}" for _, r in rows.iterrows())
        print(f"{name}: {gains} px (SIFT error minus {args.combination}'s) -> {path}")


if __name__ == "__main__":
    main()
