"""Benchmark: loading ROS bags (landmarks.data.rosbag), and the round trip synthetic world -> bag -> loader.

    python -m benchmarks.bench_rosbag [--places 30] [--traversals 3] [--frames-per-place 5]
                                      [--odometry-per-place 20] [--width 640] [--height 320]

Writes the synthetic world's traversals as bags in four formats (ROS 1 / ROS 2, raw rgb8 / JPEG at quality 95),
with ``frames-per-place`` camera frames and ``odometry-per-place`` odometry messages per metre (1 m/s: a 5 Hz camera
and 20 Hz odometry by default), then for each format prints:

- scan: the loader's pass over the bags (every image and odometry message deserialised, places sampled), in
  milliseconds per 1000 messages (median of ``--repeat`` scans, after a warm-up that pays the imports);
- read: decoding the sampled place images from the bags, in milliseconds per image (and per 1000 images);
- round trip against the direct synthetic loader: records (places, traversals, times) equal, pairs' ground-truth
  shifts equal, images bit-identical (raw) or the codec's error (JPEG: mean and max absolute error, PSNR).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from landmarks.data.rosbag import load_rosbag
from landmarks.data.synthetic import synthetic_dataset
from landmarks.data.synthetic.bags import write_synthetic_bags


def message_count(root: Path) -> int:
    from rosbags.highlevel import AnyReader

    total = 0
    for p in sorted(root.iterdir()):
        if p.suffix == ".bag" or p.is_dir():
            with AnyReader([p]) as reader:
                total += reader.message_count
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--places", type=int, default=30)
    ap.add_argument("--traversals", type=int, default=3)
    ap.add_argument("--frames-per-place", type=int, default=5)
    ap.add_argument("--odometry-per-place", type=int, default=20)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=320)
    ap.add_argument("--repeat", type=int, default=3, help="scans per format; the median is printed")
    args = ap.parse_args()
    ds = synthetic_dataset(n_places=args.places, n_traversals=args.traversals, width=args.width, height=args.height,
                           closed=True)
    cache: dict = {}
    warm = Path(tempfile.mkdtemp(prefix="bench_rosbag_warm_"))
    for ros2 in (False, True):  # imports and rosbags' per-type code generation, once, outside the timings
        write_synthetic_bags(synthetic_dataset(n_places=2, n_traversals=1, width=64, height=32, closed=True),
                             warm / str(ros2), ros2=ros2, frames_per_place=1, odometry_per_place=2)
        load_rosbag(warm / str(ros2), "/camera/image_raw", "/odom", progress=False)
    shutil.rmtree(warm, ignore_errors=True)
    tmp = Path(tempfile.mkdtemp(prefix="bench_rosbag_"))
    print(f"synthetic world: {args.places} places x {args.traversals} traversals at {args.width}x{args.height}, "
          f"{args.frames_per_place} frames and {args.odometry_per_place} odometry messages per metre")
    print(f"{'format':10s} {'messages':>8s} {'MB':>7s} {'scan ms/1000 msg':>17s} {'read ms/image':>14s} "
          f"{'records':>8s} {'shifts':>7s}  images")
    try:
        for ros2 in (False, True):
            for compressed in (False, True):
                name = ("ros2" if ros2 else "ros1") + ("-jpeg" if compressed else "-raw")
                out = tmp / name
                write_synthetic_bags(ds, out, ros2=ros2, compressed=compressed,
                                     frames_per_place=args.frames_per_place,
                                     odometry_per_place=args.odometry_per_place, frame_cache=cache)
                n_msg = message_count(out)
                size_mb = sum(f.stat().st_size for f in out.rglob("*") if f.is_file()) / 2**20
                scans = []
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    with warnings.catch_warnings():
                        warnings.simplefilter("error")  # the round trip must not leave a gap
                        bag = load_rosbag(out, "/camera/image_raw", "/odom", progress=False)
                    scans.append(time.perf_counter() - t0)
                scan = float(np.median(scans))
                t0 = time.perf_counter()
                images = {r.image_id: bag.read_image(r.image_id) for r in bag.records}
                read = (time.perf_counter() - t0) / len(images)
                same_records = [(r.image_id, r.place, r.traversal, r.time) for r in bag.records] == \
                               [(r.image_id, r.place, r.traversal, r.time) for r in ds.records]
                shift_diff = max(abs(a.gt_px - b.gt_px) for a, b in zip(bag.pairs, ds.pairs)) \
                    if len(bag.pairs) == len(ds.pairs) and all(
                        (a.map_id, a.query_id) == (b.map_id, b.query_id) for a, b in zip(bag.pairs, ds.pairs)) \
                    else float("nan")
                diffs = [np.abs(images[r.image_id].astype(np.int16) - ds.read_image(r.image_id)) for r in ds.records]
                if all(not d.any() for d in diffs):
                    img_text = "bit-identical"
                else:
                    mse = np.mean([np.mean(d.astype(np.float64) ** 2) for d in diffs])
                    img_text = (f"codec error: mean {np.mean([d.mean() for d in diffs]):.2f}, "
                                f"max {max(int(d.max()) for d in diffs)} grey levels, PSNR {10 * np.log10(255**2 / mse):.1f} dB")
                print(f"{name:10s} {n_msg:8d} {size_mb:7.1f} {1e3 * scan / n_msg * 1000:17.1f} {1e3 * read:14.2f} "
                      f"{'equal' if same_records else 'DIFFER':>8s} {shift_diff:7.1g}  {img_text}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
