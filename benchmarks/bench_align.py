"""Benchmark: seconds per pair of every aligner (matching only; detections are given) on constructed inputs.

    PYTHONPATH=src python benchmarks/bench_align.py [--pairs 20] [--width 320] [--height 160] [--detections 8]

Each pair is a textured scene with ``--detections`` elliptical landmarks, the query cropped ``k`` px to the side
of the map (k varies per pair), with sensor noise. Prints, per aligner, the mean seconds per pair, the mean
absolute error against the constructed shift (a sanity check, not an evaluation) and the undecided count.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np
from omegaconf import OmegaConf

from landmarks.align.colour_hist import ColourHistAligner
from landmarks.align.conv import ConvAligner
from landmarks.align.conv_colour import ConvColourAligner
from landmarks.align.fused import FusedAligner
from landmarks.align.mean_colour import MeanColourAligner
from landmarks.align.position import PositionAligner
from landmarks.align.sift import SiftAligner
from landmarks.align.sift_masked import SiftMaskedAligner
from landmarks.align.template import TemplateAligner
from landmarks.types.detections import Detections


def smooth_noise(rng: np.random.Generator, shape: tuple[int, ...], sigma: float) -> np.ndarray:
    n = cv2.GaussianBlur(rng.random(shape).astype(np.float32), (0, 0), sigma)
    return (n - n.min()) / (n.max() - n.min() + 1e-9)


CONF = Path(__file__).resolve().parents[1] / "conf"
#: Pixel parameters at the project's reference width (conf/rectify.yaml, the one value).
REF = dict(reference_width=OmegaConf.load(CONF / "rectify.yaml").reference_width)


def sift_settings(name: str) -> dict:
    """``SiftAligner`` keyword arguments from their one home, conf/aligner/<name>.yaml (sift: the baseline,
    sift_study: the study's)."""
    cfg = OmegaConf.merge({"rectify": OmegaConf.load(CONF / "rectify.yaml")},
                          {"aligner": OmegaConf.load(CONF / "aligner" / f"{name}.yaml")})
    impl = OmegaConf.to_container(cfg.aligner.impl, resolve=True)
    impl.pop("_target_")
    return impl


def make_pair(rng: np.random.Generator, width: int, height: int, n_det: int, shift: int):
    """(map_img, query_img, map_det, query_det) with true shift ``shift`` = x(query) - x(map)."""
    margin = abs(shift) + 1
    canvas_w = width + 2 * margin
    scale = width / 320
    texture = 0.6 * smooth_noise(rng, (height, canvas_w, 3), 1.5 * scale)
    texture += 0.4 * smooth_noise(rng, (height, canvas_w, 3), 5.0 * scale)
    canvas = 40 + 175 * texture
    yy, xx = np.mgrid[0:height, 0:canvas_w]
    masks = []
    for _ in range(n_det):
        cx, cy = rng.uniform(margin, margin + width), rng.uniform(0.1, 0.9) * height
        rx, ry = rng.uniform(8, 30) * scale, rng.uniform(8, 25) * scale
        m = ((xx - cx) / rx) ** 2 + ((yy - cy) / ry) ** 2 <= 1.0
        canvas[m] = rng.uniform(30, 230, 3) * (0.75 + 0.5 * smooth_noise(rng, (height, canvas_w), scale))[m][:, None]
        masks.append(m)
    canvas = np.clip(canvas, 0, 255).astype(np.uint8)
    masks = np.array(masks)
    m0, q0 = margin, margin - shift
    map_img, query_img = canvas[:, m0 : m0 + width], canvas[:, q0 : q0 + width]
    query_img = np.clip(query_img + rng.normal(0, 3, query_img.shape), 0, 255).astype(np.uint8)
    return (
        np.ascontiguousarray(map_img),
        query_img,
        Detections.from_masks(masks[:, :, m0 : m0 + width]),
        Detections.from_masks(masks[:, :, q0 : q0 + width]),
    )


def aligners() -> dict:
    return {
        "sift (default)": SiftAligner(**sift_settings("sift")),
        "sift (study: ratio)": SiftAligner(**sift_settings("sift_study")),
        "template (T)": TemplateAligner(**REF),
        "conv (S)": ConvAligner(**REF),
        "conv_colour (SC)": ConvColourAligner(**REF),
        "sift_masked (F)": SiftMaskedAligner(**sift_settings("sift")),
        "position (P)": PositionAligner(**REF),
        "mean_colour (C)": MeanColourAligner(**REF),
        "colour_hist (CH)": ColourHistAligner(**REF),
        "fused (P + SIFT)": FusedAligner(PositionAligner(**REF), fine=SiftAligner(**sift_settings("sift")), **REF),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=20)
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=160)
    parser.add_argument("--detections", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    max_shift = args.width // 8
    shifts = rng.integers(-max_shift, max_shift + 1, args.pairs)
    pairs = [make_pair(rng, args.width, args.height, args.detections, int(k)) for k in shifts]
    print(f"{args.pairs} pairs at {args.width}x{args.height}, {args.detections} detections per image, "
          f"shifts in [-{max_shift}, {max_shift}] px")
    print(f"{'aligner':22s} {'s/pair':>9s} {'mean err px':>12s} {'undecided':>10s}")
    for name, aligner in aligners().items():
        errors, undecided, seconds = [], 0, 0.0
        for (map_img, query_img, map_det, query_det), k in zip(pairs, shifts):
            if not aligner.uses_detections:
                map_det = query_det = None
            t0 = time.perf_counter()
            result = aligner(map_img, query_img, map_det, query_det)
            seconds += time.perf_counter() - t0
            errors.append(abs(result.shift_px - k))
            undecided += not result.ok
        print(f"{name:22s} {seconds / len(pairs):9.4f} {np.mean(errors):12.2f} {undecided:10d}")


if __name__ == "__main__":
    main()
