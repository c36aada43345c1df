"""``landmarks-repeat MAP RECORDING... --out DIR``: a recorded repeat against a taught route map, frame by frame.

RECORDING: a ROS 1 bag, a ROS 2 bag folder (or a split recording's parts, in order), or an image folder of the
folders format (``<traversal>/<place>.png``). Writes into DIR: ``frames.csv`` (one row per frame: stamp, distance,
place, shift, votes, latency, aligned or dropped, ground truth and error, flagged), ``summary.json`` and, for a bag,
``correction.bag`` (ROS 1) or ``correction/`` (ROS 2) with the correction topic (``landmarks.robot.outputs``).
``--realtime`` drops the frames this CPU cannot keep up with, as the robot would; the default aligns every frame.
``--workers N`` keeps N frames in flight (one core each): more frames a second, each with the latency of one core.
No Hydra, DVC or paths from config: the map file holds everything (``python -m stages.teach`` writes it).
"""

from __future__ import annotations

import argparse
import math
import sys
from contextlib import nullcontext
from pathlib import Path

import numpy as np
from tqdm import tqdm

from landmarks.artifacts.atomic import write_json_atomic
from landmarks.data.records import DataError
from landmarks.navigation.replay import neighbour_support, place_thresholds, pooled, replay, summary, support_threshold
from landmarks.navigation.route_map import RouteMap
from landmarks.realtime.in_flight import one_thread_per_frame
from landmarks.robot.outputs import write_correction_bag, write_frames_csv
from landmarks.robot.recording import Preparation, bag_frames, folder_frames


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="landmarks-repeat", description=__doc__.splitlines()[0])
    p.add_argument("map", type=Path, help="the route map file (python -m stages.teach)")
    p.add_argument("recording", type=Path, nargs="+", help="a bag, a ROS 2 bag folder, a split bag's parts, or an "
                   "image folder")
    p.add_argument("--out", type=Path, required=True, help="the folder for frames.csv, summary.json, the bag")
    p.add_argument("--realtime", action="store_true", help="drop the frames the aligner cannot keep up with")
    p.add_argument("--workers", type=positive_int, default=1, help="frames in flight: this many aligners, each with "
                   "its own copy of the map (read once more each) and one thread (PyTorch, OpenCV, BLAS); 1: one "
                   "aligner on every core")
    p.add_argument("--image-topic", default="/camera/image_raw")
    p.add_argument("--odometry-topic", default="/odom")
    p.add_argument("--camera-info-topic", default=None, help="undistort with the bag's CameraInfo")
    p.add_argument("--min-step-m", type=float, default=0.01, help="odometry steps below this are not distance")
    p.add_argument("--camera-hz", type=float, default=5.0, help="an image folder's frame rate (it has no stamps)")
    p.add_argument("--ground-truth", type=Path, default=None, help="ground_truth.csv (traversal,place,shift_px)")
    p.add_argument("--map-traversal", default=None, help="the map's name in the ground truth (its rows are "
                   "subtracted; default: none, shifts relative to the map already)")
    p.add_argument("--alpha", type=float, default=0.05, help="flag a frame whose support is below this quantile "
                   "of the map's self-support (0: no flags)")
    p.add_argument("--calibration", choices=("pooled", "per-place"), default="pooled", help="the flag's threshold: "
                   "the alpha quantile of the map's self-support pooled over its places, or one per place "
                   "(landmarks.navigation.replay.place_thresholds)")
    p.add_argument("--correction-topic", default="/landmarks/correction")
    return p


def is_bag(path: Path) -> bool:
    return path.suffix == ".bag" or (path / "metadata.yaml").is_file()


def run(args: argparse.Namespace) -> dict:
    route = RouteMap.load(args.map)
    prov = route.info.get("provenance", {})
    rect = prov.get("rectify") or {}
    if "working_size" not in rect:
        raise DataError(f"{args.map}: the map records no rectification (taught by an older stages.teach?)")
    prepare = Preparation(tuple(rect["working_size"]), int(rect.get("pyramid_levels", 0)))
    spacing = float(prov.get("place_spacing_m", 1.0))
    bags = [is_bag(p) for p in args.recording]
    if any(bags) and not all(bags) or (not any(bags) and len(args.recording) != 1):
        raise DataError(f"{args.recording[0]}: give one image folder, or the bag parts of one recording")
    if all(bags):
        frames, name = bag_frames(args.recording, prepare, image_topic=args.image_topic,
                                  odometry_topic=args.odometry_topic, camera_info_topic=args.camera_info_topic,
                                  min_step_m=args.min_step_m, spacing_m=spacing, ground_truth=args.ground_truth,
                                  map_traversal=args.map_traversal)
    else:
        frames, name = folder_frames(args.recording[0], prepare, spacing, args.camera_hz, args.ground_truth,
                                     args.map_traversal), args.recording[0].name
    threshold = None
    if args.alpha > 0:
        support = neighbour_support(route)
        threshold = (place_thresholds(support, args.alpha) if args.calibration == "per-place"
                     else support_threshold(pooled(support), args.alpha))
    replicas = [RouteMap.load(args.map) for _ in range(args.workers - 1)]
    with tqdm(total=len(frames), unit="frame", desc=f"repeat {name}") as bar, \
            (one_thread_per_frame() if replicas else nullcontext()):
        results = replay(route, frames, realtime=args.realtime, threshold=threshold, progress=bar.update,
                         replicas=replicas)
    out = args.out
    write_frames_csv(out / "frames.csv", results)
    stats = {"map": str(args.map), "recording": [str(p) for p in args.recording], "traversal": name,
             "mode": "realtime" if args.realtime else "offline", "workers": args.workers,
             "calibration": args.calibration,
             "support_threshold": (float(np.median(list(threshold.values()))) if isinstance(threshold, dict)
                                   else threshold),
             "alpha": args.alpha, "combination": prov.get("combination"), **summary(results, args.workers)}
    if all(bags):
        ros2 = (args.recording[0] / "metadata.yaml").is_file()
        bag = out / ("correction" if ros2 else "correction.bag")
        stats["correction_messages"] = write_correction_bag(bag, results, ros2=ros2, topic=args.correction_topic)
        stats["correction_bag"] = str(bag)
    write_json_atomic(out / "summary.json", {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                                            for k, v in stats.items()})
    return stats


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    try:
        stats = run(args)
    except (DataError, OSError) as exc:
        print(f"error: {str(exc).splitlines()[0]}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("interrupted: nothing half-written is left (outputs are written whole at the end)", file=sys.stderr)
        sys.exit(130)
    line = f"{stats['traversal']}: {stats['aligned']} of {stats['frames']} frames aligned ({stats['dropped']} dropped)"
    if "latency_median_s" in stats:
        line += f", latency median {stats['latency_median_s'] * 1e3:.0f} ms, p95 {stats['latency_p95_s'] * 1e3:.0f} ms"
    if "mean_error_px" in stats:
        line += f", mean error {stats['mean_error_px']:.2f} px over {stats['scored']} scored frames"
    print(line + f", {stats['flagged']} flagged -> {args.out}")


if __name__ == "__main__":
    main()
