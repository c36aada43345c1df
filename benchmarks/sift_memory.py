"""Peak memory of SIFT matching against the image size: the banded, blocked matcher against the dense matrix.

    python -m benchmarks.sift_memory [--data ../shared/data] [--sizes 320x120,640x240,1280x480,320x3200]
                                     [--dense-limit-gb 4] [key=value ...]

Each size is a stromovka image pair (its first pair: place 0, summer against winter, as the project's loader reads
it, conf/dataset/stromovka.yaml; ``--data DIR``: from DIR/stromovka) resized to that width and, for sizes taller
than the image's aspect, tiled vertically (a 320 x 3200 strip: ten images one above the other). Every size runs in
its own process, so the peak resident memory (``ru_maxrss``) is that size's alone. Printed per size and matcher:
keypoints per image, the peak memory that numpy allocated while matching (``tracemalloc``), the process's peak
resident memory (extraction included: OpenCV's pyramid; the pair is read by a process of its own and handed over in
a scratch file, so neither the configuration nor the loaders count), and the seconds of matching. The dense matrix is only
tried where its (Q, M) float32 matrix fits ``--dense-limit-gb``; above that it is reported, not run. SIFT is the
baseline's settings (conf/aligner/sift.yaml); the ``key=value`` overrides compose both as a stage composes them.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import cv2
import numpy as np

from benchmarks import add_overrides, parse_args

ROOT = Path(__file__).resolve().parents[1]


def image_of_size(rgb: np.ndarray, width: int, height: int) -> np.ndarray:
    tile_h = int(round(rgb.shape[0] * width / rgb.shape[1]))
    tile = cv2.resize(rgb, (width, tile_h), interpolation=cv2.INTER_AREA)
    reps = -(-height // tile_h)
    return np.ascontiguousarray(np.concatenate([tile] * reps, axis=0)[:height])


def stromovka_pair(data: Path | None, overrides: list[str]) -> tuple[np.ndarray, np.ndarray, dict] | str:
    """The first stromovka pair's map and query images (source size) and the baseline SIFT's settings, or the line
    that says the data set is missing."""
    from benchmarks.tune_sift import dataset_overrides, missing_root, sift_settings
    from stages.cli import compose_config
    from stages.rectify import load_dataset

    with compose_config(dataset_overrides("stromovka", data, overrides)) as cfg:
        line = missing_root(cfg)
        if line:
            return line
        dataset = load_dataset(cfg)
        pair = dataset.pairs[0]
        return dataset.read_image(pair.map_id), dataset.read_image(pair.query_id), sift_settings(cfg)


def measure(inputs: Path, width: int, height: int, matcher: str, dense_limit_gb: float) -> dict:
    """One size and matcher, in this process, on the pair and settings ``main`` left in ``inputs`` (this process
    imports neither the configuration nor the loaders: its peak memory is matching's and extraction's)."""
    from landmarks.align.matching import euclidean_distances, match_positions
    from landmarks.align.sift import SiftAligner

    pair = np.load(inputs / "pair.npz")
    aligner = SiftAligner(**json.loads((inputs / "sift.json").read_text()))  # the baseline: every keypoint
    m = aligner.features(image_of_size(pair["map"], width, height))
    q = aligner.features(image_of_size(pair["query"], width, height))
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
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder holding stromovka/ (default: conf's dataset.loader.root)")
    parser.add_argument("--sizes", default="320x120,640x240,1280x480,320x3200")
    parser.add_argument("--dense-limit-gb", type=float, default=4.0)
    parser.add_argument("--one", help=argparse.SUPPRESS)  # internal: WIDTHxHEIGHT:matcher, run in this process
    parser.add_argument("--inputs", type=Path, help=argparse.SUPPRESS)  # internal: the pair and settings for --one
    parser.add_argument("--prepare", type=Path, help=argparse.SUPPRESS)  # internal: write them there
    add_overrides(parser)
    args = parse_args(parser)
    if args.one:
        size, matcher = args.one.split(":")
        w, h = (int(v) for v in size.split("x"))
        print(json.dumps(measure(args.inputs, w, h, matcher, args.dense_limit_gb)))
        return
    if args.prepare:
        prepare(args.data, args.overrides, args.prepare)
        return
    # This process stays small: Linux keeps a process's peak RSS across exec, so every child starts from it. The
    # configuration and the loaders run in a process of their own (--prepare), which leaves the pair in a file.
    inputs = Path(tempfile.mkdtemp(prefix="sift_memory_"))
    try:
        data = ["--data", str(args.data)] if args.data is not None else []
        out = subprocess.run([sys.executable, "-m", "benchmarks.sift_memory", "--prepare", str(inputs), *data,
                              *args.overrides], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        if out.strip():  # the data set is missing: the line says so
            print(out.strip())
            return
        run_sizes(args, inputs)
    finally:
        shutil.rmtree(inputs, ignore_errors=True)


def prepare(data: Path | None, overrides: list[str], inputs: Path) -> None:
    """Write the first stromovka pair and the baseline's settings to ``inputs``; print the line if it is missing."""
    found = stromovka_pair(data, overrides)
    if isinstance(found, str):
        print(found)
        return
    map_rgb, query_rgb, settings = found
    np.savez(inputs / "pair.npz", map=map_rgb, query=query_rgb)
    (inputs / "sift.json").write_text(json.dumps(settings))


def run_sizes(args: argparse.Namespace, inputs: Path) -> None:
    print(f"{'size':>9s} {'matcher':>7s} {'keypts':>7s} {'matches':>7s} {'match peak MB':>13s} "
          f"{'process peak MB':>15s} {'match s':>8s}")
    for size in args.sizes.split(","):
        for matcher in ("dense", "band"):
            cmd = [sys.executable, "-m", "benchmarks.sift_memory", "--dense-limit-gb", str(args.dense_limit_gb),
                   "--one", f"{size}:{matcher}", "--inputs", str(inputs)]
            out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            if "skipped" in r:
                print(f"{r['size']:>9s} {matcher:>7s} {r['keypoints']:7d}   not run: {r['skipped']}", flush=True)
                continue
            print(f"{r['size']:>9s} {matcher:>7s} {r['keypoints']:7d} {r['matches']:7d} {r['match_peak_mb']:13.1f} "
                  f"{r['process_peak_rss_mb']:15.0f} {r['match_s']:8.2f}", flush=True)


if __name__ == "__main__":
    main()
