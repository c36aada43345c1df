"""Tune the SIFT baseline on the real data sets: error and speed of each variant, and the sign convention check.

    PYTHONPATH=src python benchmarks/tune_sift.py [--data ../shared/data] [--variants default,study-ratio]
                                                  [--datasets planetarium,stromovka] [--limit N]

Data (../shared/data/README.md): all images 1024 x 384, preprocessed as the pipeline does (resize to 640 wide,
INTER_AREA, then one pyrDown: 320 x 120); ground truth in px at 1024 wide, scaled by 320 / 1024.
- planetarium: 5 places x 12 visits; every pair of visits i < j of a place (330 pairs): map = visit i,
  query = visit j, gt = angles[place][j] - angles[place][i].
- stromovka: map season_00/N, query season_01/N, gt = dx of line N of season_01/displacements.txt (101 pairs).

Prints per variant and data set: mean / median absolute error (px at 320 wide), failure rate (error > 70 px),
undecided count and seconds per pair (aligner call: extraction + matching + voting). Then checks the sign of the
ground truth: the default variant's estimates must agree with +gt, not -gt.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from omegaconf import OmegaConf

from landmarks.align.sift import SiftAligner

CONF = Path(__file__).resolve().parents[1] / "conf"
#: The width the pixel parameters are stated at (conf/rectify.yaml, the one value).
REFERENCE_WIDTH = int(OmegaConf.load(CONF / "rectify.yaml").reference_width)


def conf_settings(aligner: str) -> dict:
    """``SiftAligner`` keyword arguments of conf/aligner/<aligner>.yaml (a file without a defaults list)."""
    impl = OmegaConf.to_container(OmegaConf.load(CONF / "aligner" / f"{aligner}.yaml").impl, resolve=False)
    impl.pop("_target_")
    return {**impl, "reference_width": REFERENCE_WIDTH}

WIDTH = 320
SOURCE_WIDTH = 1024
FAIL_PX = float(OmegaConf.load(CONF / "score.yaml").failure_px)  # the failure threshold at REFERENCE_WIDTH

# name -> constructor keyword arguments of SiftAligner. PLAIN is OpenCV's SIFT at contrast threshold 0 (the study's
# extraction); each line changes one thing against a neighbour, so the table reads as an ablation: matching rule,
# vertical limit after vs. during matching, voting window, then extraction (RootSIFT, octave layers, CLAHE,
# upsampling) and the same ablations around the chosen default (conf/aligner/sift.yaml; a variant overrides it).
PLAIN = dict(n_octave_layers=3, root_sift=False)
VARIANTS: dict[str, dict] = {
    "study-ratio": dict(PLAIN, matcher="ratio", vertical="filter", window_px=5),
    "study-crosscheck": dict(PLAIN, matcher="mutual", vertical="filter", window_px=5),
    "nn-filter-w5": dict(PLAIN, matcher="nn", vertical="filter", window_px=5),
    "nn-guided-w5": dict(PLAIN, matcher="nn", vertical="guided", window_px=5),
    "nn-guided-w12": dict(PLAIN, matcher="nn", vertical="guided", window_px=12),
    "mutual-guided-w12": dict(PLAIN, matcher="mutual", vertical="guided", window_px=12),
    "mutual-guided-w12-root": dict(PLAIN, matcher="mutual", vertical="guided", window_px=12, root_sift=True),
    "mutual-guided-w12-layers5": dict(PLAIN, matcher="mutual", vertical="guided", window_px=12, n_octave_layers=5),
    "default": dict(),  # = mutual-guided-w12 + RootSIFT + 5 octave layers
    "default-nn": dict(matcher="nn"),
    "default-ratio": dict(matcher="ratio"),
    "default-filter": dict(vertical="filter"),
    "default-w5": dict(window_px=5),
    "default-w20": dict(window_px=20),
    "default-dy15": dict(max_dy_px=15),
    "default-clahe2": dict(clahe_clip=2.0),
    "default-up2": dict(upsample=2.0),
}


def preprocess(rgb: np.ndarray) -> np.ndarray:
    """The pipeline's evaluation resolution: resize to 640 wide (aspect kept, INTER_AREA), then pyrDown."""
    h, w = rgb.shape[:2]
    half = cv2.resize(rgb, (2 * WIDTH, int(round(h * 2 * WIDTH / w))), interpolation=cv2.INTER_AREA)
    return cv2.pyrDown(half)


def read_rgb(path: Path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise SystemExit(f"{path}: cannot read image")
    return preprocess(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


Pairs = list[tuple[str, str, float]]  # (map id, query id, gt px at WIDTH)


def load_planetarium(root: Path) -> tuple[dict[str, np.ndarray], Pairs]:
    angles = np.loadtxt(root / "ground_truth" / "angles.txt")  # (place, visit)
    images, pairs = {}, []
    for place in range(angles.shape[0]):
        for visit in range(angles.shape[1]):
            name = f"{visit + 1:02d}{place + 1:02d}"
            images[name] = read_rgb(root / "images" / f"{name}.png")
        for i, j in itertools.combinations(range(angles.shape[1]), 2):
            gt = (angles[place, j] - angles[place, i]) * WIDTH / SOURCE_WIDTH
            pairs.append((f"{i + 1:02d}{place + 1:02d}", f"{j + 1:02d}{place + 1:02d}", gt))
    return images, pairs


def load_stromovka(root: Path) -> tuple[dict[str, np.ndarray], Pairs]:
    dx = np.loadtxt(root / "season_01" / "displacements.txt")[:, 0]
    images, pairs = {}, []
    for i, d in enumerate(dx):
        images[f"s0/{i}"] = read_rgb(root / "season_00" / f"{i:09d}.png")
        images[f"s1/{i}"] = read_rgb(root / "season_01" / f"{i:09d}.png")
        pairs.append((f"s0/{i}", f"s1/{i}", d * WIDTH / SOURCE_WIDTH))
    return images, pairs


LOADERS = {"planetarium": load_planetarium, "stromovka": load_stromovka}


def evaluate(aligner, images: dict[str, np.ndarray], pairs: Pairs) -> dict:
    """Estimates, errors, undecided count and mean seconds per pair of ``aligner`` on ``pairs``."""
    est, gt, ok, seconds = [], [], [], 0.0
    for map_id, query_id, g in pairs:
        t0 = time.perf_counter()
        result = aligner(images[map_id], images[query_id], None, None)
        seconds += time.perf_counter() - t0
        est.append(result.shift_px)
        gt.append(g)
        ok.append(result.ok)
    est, gt = np.array(est), np.array(gt)
    return {"est": est, "gt": gt, "err": np.abs(est - gt), "undecided": int(len(ok) - sum(ok)),
            "s_per_pair": seconds / len(pairs)}


def sign_check(name: str, r: dict) -> bool:
    """Print how well the estimates agree with +gt and with -gt; True when +gt (the README's sign) wins."""
    est, gt = r["est"], r["gt"]
    err_plus, err_minus = np.abs(est - gt), np.abs(est + gt)
    big = np.abs(gt) > 10  # pairs whose sign is unambiguous at the annotation noise
    agree = float(np.mean(np.sign(est[big]) == np.sign(gt[big]))) if big.any() else float("nan")
    corr = float(np.corrcoef(est, gt)[0, 1])
    holds = np.median(err_plus) < np.median(err_minus) and corr > 0
    print(f"  {name:12s} corr(est, gt) {corr:+.3f}; sign agreement on |gt| > 10 px: {100 * agree:.1f} %; "
          f"median error with +gt {np.median(err_plus):.2f} px, with -gt {np.median(err_minus):.2f} px -> "
          + ("README sign holds" if holds else "!!! SIGN MISMATCH: the data's sign is the opposite of the README !!!"))
    return holds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_data = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
    parser.add_argument("--data", type=Path, default=default_data)
    parser.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated names: " + ", ".join(VARIANTS))
    parser.add_argument("--datasets", default="planetarium,stromovka")
    parser.add_argument("--limit", type=int, default=0, help="use only the first N pairs of each data set (0: all)")
    args = parser.parse_args()

    if not args.data.is_dir():
        print(f"skipped: no data folder at {args.data} (see ../shared/data/README.md)")
        return
    unknown = [v for v in args.variants.split(",") if v not in VARIANTS]
    if unknown:
        raise SystemExit(f"unknown variants {unknown}; known: {list(VARIANTS)}")
    cv2.setNumThreads(1)  # timings per pair on one core, comparable between variants and machines

    data = {}
    for name in args.datasets.split(","):
        images, pairs = LOADERS[name](args.data / name)
        data[name] = (images, pairs[: args.limit] if args.limit else pairs)
        print(f"{name}: {len(data[name][1])} pairs, images {next(iter(images.values())).shape}")

    print(f"\n{'variant':26s} {'dataset':12s} {'mean':>7s} {'median':>7s} {'fail%':>6s} {'undec':>5s} {'s/pair':>7s}")
    results = {}
    for variant in args.variants.split(","):
        aligner = SiftAligner(**{**conf_settings("sift"), **VARIANTS[variant]})
        for name, (images, pairs) in data.items():
            r = evaluate(aligner, images, pairs)
            results[variant, name] = r
            print(f"{variant:26s} {name:12s} {r['err'].mean():7.2f} {np.median(r['err']):7.2f} "
                  f"{100 * np.mean(r['err'] > FAIL_PX):6.1f} {r['undecided']:5d} {r['s_per_pair']:7.3f}", flush=True)

    variants = args.variants.split(",")
    check = "default" if "default" in variants else variants[0]
    print(f"\nsign check (variant {check}): estimates against +gt and -gt")
    holds = [sign_check(name, results[check, name]) for name in data]
    if not all(holds):
        sys.exit(1)


if __name__ == "__main__":
    main()
