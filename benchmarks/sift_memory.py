"""Peak memory of SIFT matching against the image size: the banded, blocked matcher against the dense matrix.

    PYTHONPATH=src python benchmarks/sift_memory.py [--data ../shared/data] [--sizes 320x120,640x240,1280x480,320x3200]
                                                    [--dense-limit-gb 4]

Each size is a stromovka image pair (place 0, summer against winter) resized to that width and, for sizes taller
than the image's aspect, tiled vertically (a 320 x 3200 strip: ten images one above the other). Every size runs in
its own process, so the peak resident memory (``ru_maxrss``) is that size's alone. Printed per size and matcher:
keypoints per image, the peak memory that numpy allocated while matching (``tracemalloc``), the process's peak
resident memory (extraction included: OpenCV's pyramid), and the seconds of matching. The dense matrix is only
tried where its (Q, M) float32 matrix fits ``--dense-limit-gb``; above that it is reported, not run.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def image_of_size(path: Path, width: int, height: int) -> np.ndarray:
    rgb = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    tile_h = int(round(rgb.shape[0] * width / rgb.shape[1]))
    tile = cv2.resize(rgb, (width, tile_h), interpolation=cv2.INTER_AREA)
    reps = -(-height // tile_h)
    return np.ascontiguousarray(np.concatenate([tile] * reps, axis=0)[:height])


def measure(data: Path, width: int, height: int, matcher: str, dense_limit_gb: float) -> dict:
    """One size and matcher, in this process."""
    from landmarks.align.matching import euclidean_distances, match_positions
    from tune_sift import conf_settings

    from landmarks.align.sift import SiftAligner

    aligner = SiftAligner(**conf_settings("sift"))  # the baseline: contrast threshold 0, every keypoint
    root = data / "stromovka"
    m = aligner.features(image_of_size(root / "season_00" / "000000000.png", width, height))
    q = aligner.features(image_of_size(root / "season_01" / "000000000.png", width, height))
    dense_gb = 4 * len(m) * len(q) / 1e9
    row = {"size": f"{width}x{height}", "matcher": matcher, "keypoints": (len(m) + len(q)) // 2,
           "dense_matrix_gb": dense_gb}
    if matcher == "dense" and dense_gb > dense_limit_gb:
        return {**row, "skipped": f"the dense matrix alone needs {dense_gb:.1f} GB"}
    max_dy = aligner.max_dy_px * width / aligner.reference_width
    tracemalloc.start()
    t0 = time.perf_counter()
    if matcher == "dense":
        dx = match_positions(m.xy, q.xy, euclidean_distances(q.desc, m.desc), "mutual", 0.8, max_dy, True)
    else:
        dx = aligner.match(m, q, width)
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {**row, "matches": int(len(dx)), "match_peak_mb": peak / 1e6, "match_s": seconds,
            "process_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT / ".." / "shared" / "data")
    parser.add_argument("--sizes", default="320x120,640x240,1280x480,320x3200")
    parser.add_argument("--dense-limit-gb", type=float, default=4.0)
    parser.add_argument("--one", help=argparse.SUPPRESS)  # internal: WIDTHxHEIGHT:matcher, run in this process
    args = parser.parse_args()
    if args.one:
        size, matcher = args.one.split(":")
        w, h = (int(v) for v in size.split("x"))
        print(json.dumps(measure(args.data, w, h, matcher, args.dense_limit_gb)))
        return
    if not (args.data / "stromovka").is_dir():
        print(f"skipped: no stromovka data at {args.data} (see ../shared/data/README.md)")
        return
    print(f"{'size':>9s} {'matcher':>7s} {'keypts':>7s} {'matches':>7s} {'match peak MB':>13s} "
          f"{'process peak MB':>15s} {'match s':>8s}")
    for size in args.sizes.split(","):
        for matcher in ("dense", "band"):
            cmd = [sys.executable, __file__, "--data", str(args.data), "--dense-limit-gb", str(args.dense_limit_gb),
                   "--one", f"{size}:{matcher}"]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            if "skipped" in r:
                print(f"{r['size']:>9s} {matcher:>7s} {r['keypoints']:7d}   not run: {r['skipped']}", flush=True)
                continue
            print(f"{r['size']:>9s} {matcher:>7s} {r['keypoints']:7d} {r['matches']:7d} {r['match_peak_mb']:13.1f} "
                  f"{r['process_peak_rss_mb']:15.0f} {r['match_s']:8.2f}", flush=True)


if __name__ == "__main__":
    main()
