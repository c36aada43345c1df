"""The study on the robot, measured on the synthetic world: teach a route map, replay a held-out repeat as a bag.

    python -m benchmarks.robot_repeat [--combinations none-sift none-aliked ...] [--rates 0.5 5 15 30] [key=value ...]

Needs the default study's synthetic results (rectify, and for a landmark combination its trained detector:
``dvc repro`` or the stages by hand), found where the configuration (``dataset=synthetic`` composed with the
``key=value`` overrides as a stage composes it, e.g. ``pipeline.results=...``) puts them; ``stages.teach`` gets the
same overrides. For each combination and scenario (teach Sunday 10:00, repeat Sunday 22:00;
teach Saturday 22:00, repeat Monday 04:30 at dawn: see ``SCENARIOS``), it

1. teaches the map with ``python -m stages.teach`` (the map file's size per place, its load time);
2. writes the repeat traversal's images as a bag with the project's bag writer (``landmarks.data.rosbag.write_bag``),
   one frame per place with its odometry exactly there, stamped ``1 / rate`` apart, and the ground truth relative
   to the taught traversal (both shifts are the world's own);
3. replays it with ``landmarks-repeat`` offline (the per-frame error and the latency distribution) and in real time
   at each camera rate (frames dropped, latency);
4. replays it once more as a robot that lost its place (odometry ``LOST_PLACES`` places off, no ground truth): how
   many frames the failing-repeat flag marks there, against the good repeat (its false alarms).

Prints one markdown table and writes it to ``docs/robot_figures.md`` (generated: do not edit). About 2 minutes for
SIFT on 2 cores; a learned backbone or a landmark detector adds its network's time per frame.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks import add_overrides, parse_args

ROOT = Path(__file__).resolve().parent.parent
# (name, teach traversal, repeat traversal, seconds later than that traversal's own time): the synthetic schedule's
# traversals (conf/dataset/synthetic.yaml: Saturday 04:00 plus 2 h each); the repeats are in the held-out last 8.
# The world's schedule has no 04:30 traversal, so the dawn repeat is traversal 24 (Monday 04:00, held out) rendered
# half an hour later at the same poses, with the same ground truth: conf/navigate.yaml's dawn (04:30, the sun at
# -2.3 deg).
SCENARIOS = (("day to night", 15, 21, 0.0), ("night to dawn", 9, 24, 1800.0))
# A robot that lost its place: every frame compared with the place this many places (metres) further on.
LOST_PLACES = 15


def teach(combination: str, traversal: int, out: Path, overrides: list[str]) -> float:
    method, aligner = combination.split("-", 1)
    cmd = [sys.executable, "-m", "stages.teach", "dataset=synthetic", f"+method={method}", f"+aligner={aligner}",
           f"teach.traversal={traversal}", f"teach.out={out}", *overrides]
    start = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True)
    return time.perf_counter() - start


def repeat_images(rect, dataset, repeat_trav: int, later_s: float) -> list[np.ndarray]:
    """The repeat traversal's images in place order (working resolution, as rectified): the rectified ones, or with
    ``later_s`` each pose rendered that many seconds later (the synthetic world's rectification is the identity)."""
    from landmarks.data.synthetic.camera import Pose
    from landmarks.data.synthetic.renderer import noise_seed_for, render

    records = sorted((r for r in rect.records if r.traversal == repeat_trav), key=lambda r: r.place)
    if not later_s:
        return [rect.image(r.image_id) for r in records]
    meta = dataset.meta
    return [render(meta["world"], Pose(*meta["poses"][r.image_id]), r.time + later_s, meta["camera"],
                   noise_seed_for(meta["seed"], r.image_id))[0] for r in records]


def repeat_bag(rect, images: list[np.ndarray], teach_trav: int, repeat_trav: int, rate_hz: float, folder: Path,
               lost_places: int = 0, later_s: float = 0.0) -> tuple[Path, Path]:
    """The repeat traversal's ``images`` (place order) as a bag at ``rate_hz`` and its ground truth against the
    taught traversal; ``lost_places``: the odometry off by that many places (around the closed route), a robot that
    lost its place; ``later_s``: the images' offset from the traversal's time (the bag's name, cached per scenario)."""
    from landmarks.data.rosbag import write_bag

    records = sorted((r for r in rect.records if r.traversal == repeat_trav), key=lambda r: r.place)
    stamps = [int(1_700_000_000e9 + k * 1e9 / rate_hz) for k in range(len(records))]
    spacing = float(rect.meta["source_meta"].get("place_spacing_m", 1.0))
    n = len(records)
    # lost: the same frames in the order of the places lost_places further on, so the odometry lies about them
    order = [(k + lost_places) % n for k in range(n)]
    bag = folder / f"repeat_{repeat_trav}_{later_s:g}s_{rate_hz:g}hz_{lost_places}.bag"
    if not bag.exists():  # the same traversal, rate and offset: the same bag (for every combination)
        write_bag(bag, [(t, images[j]) for t, j in zip(stamps, order)],
                  [(t, k * spacing, 0.0, 0.0) for k, t in enumerate(stamps)])
    if lost_places:
        return bag, None
    # pairs.csv: gt = shift(query) - shift(map traversal 0) at the evaluation width; relative to the taught
    # traversal: the difference of two, in source pixels
    scale = rect.meta["gt_scale_source_to_eval"]
    by = {(rect.record_by_id[p.query_id].traversal, rect.record_by_id[p.query_id].place): p.gt_px / scale
          for p in rect.pairs}
    rows = [f"{bag.stem},{r.place * spacing:g},{by[(repeat_trav, r.place)] - by.get((teach_trav, r.place), 0.0)!r}"
            for r in records if (repeat_trav, r.place) in by]
    gt = folder / f"ground_truth_{teach_trav}_{repeat_trav}_{rate_hz:g}.csv"
    gt.write_text("traversal,place,shift_px\n" + "\n".join(rows) + "\n")
    return bag, gt


def replay(map_path: Path, bag: Path, gt: Path | None, out: Path, realtime: bool, workers: int) -> dict:
    from landmarks.robot.cli import parser, run

    args = parser().parse_args([str(map_path), str(bag), "--out", str(out), "--workers", str(workers),
                                *(["--ground-truth", str(gt)] if gt else []), *(["--realtime"] if realtime else [])])
    return run(args)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--combinations", nargs="+", default=["none-sift", "none-aliked"])
    p.add_argument("--rates", nargs="+", type=float, default=[0.5, 5.0, 15.0, 30.0])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "robot_figures.md")
    p.add_argument("--teach-override", action="append", default=[], metavar="KEY=VALUE",
                   help="an override of stages.teach, e.g. model.builder.rpn_post_nms_top_n_test=50 (a lever: the "
                        "map records the detector's builder, so the repeat runs with it)")
    p.add_argument("--workers", type=int, default=1, help="frames in flight (landmarks-repeat --workers)")
    add_overrides(p)
    args = parse_args(p)
    from hydra.utils import instantiate

    from landmarks.artifacts.rectified import Rectified
    from landmarks.navigation.route_map import RouteMap
    from stages.cli import compose_config, layout_of

    with compose_config(["dataset=synthetic", *args.overrides]) as cfg:
        rect = Rectified.open(layout_of(cfg).rectified)
        dataset = instantiate(cfg.dataset.loader, _convert_="all")  # the world, to render the dawn repeat
    dropped_columns = " | ".join(f"dropped at {r:g} Hz" for r in args.rates)
    header = ("| combination | scenario | map kB / place | load s | mean error px | median | > 10 px | latency "
              f"median / p95 / max ms | frames / s | flagged: good / lost | {dropped_columns} |")
    lines = [header, "|---" * (10 + len(args.rates)) + "|"]
    # each scenario's repeat images (the dawn one rendered) and clock time, once for every combination
    repeats = {(trav, later_s) for _, _, trav, later_s in SCENARIOS}
    images_of = {rep: repeat_images(rect, dataset, *rep) for rep in repeats}
    at_of = {(trav, later_s): time.strftime("%H:%M", time.gmtime(
        min(r.time for r in rect.records if r.traversal == trav) + later_s)) for trav, later_s in repeats}
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        for combination in args.combinations:
            for name, teach_trav, repeat_trav, later_s in SCENARIOS:
                images, at = images_of[(repeat_trav, later_s)], at_of[(repeat_trav, later_s)]
                map_path = scratch / f"{combination}_{teach_trav}.routemap"
                teach(combination, teach_trav, map_path, [*args.overrides, *args.teach_override])
                start = time.perf_counter()
                route = RouteMap.load(map_path)
                load_s = time.perf_counter() - start
                per_place = map_path.stat().st_size / len(route.places) / 1e3
                bag, gt = repeat_bag(rect, images, teach_trav, repeat_trav, 1.0, scratch, later_s=later_s)
                off = replay(map_path, bag, gt, scratch / "offline", realtime=False, workers=args.workers)
                lost_bag, _ = repeat_bag(rect, images, teach_trav, repeat_trav, 1.0, scratch,
                                         lost_places=LOST_PLACES, later_s=later_s)
                lost = replay(map_path, lost_bag, None, scratch / "lost", realtime=False, workers=args.workers)
                dropped = []
                for rate in args.rates:
                    bag_r, gt_r = repeat_bag(rect, images, teach_trav, repeat_trav, rate, scratch, later_s=later_s)
                    rt = replay(map_path, bag_r, gt_r, scratch / f"rt{rate:g}", realtime=True, workers=args.workers)
                    dropped.append(f"{rt['dropped']} / {rt['frames']}")
                lat = " / ".join(f"{off[k] * 1e3:.0f}" for k in ("latency_median_s", "latency_p95_s", "latency_max_s"))
                row = (f"| {combination} | {name} ({teach_trav} -> {repeat_trav} at {at}) | {per_place:.0f} | "
                       f"{load_s:.2f} | {off['mean_error_px']:.2f} | {off['median_error_px']:.2f} | "
                       f"{off['share_over_10px']:.1%} | {lat} | {off['frames_per_s']:.1f} | "
                       f"{off['flagged']} / {lost['flagged']} of {off['frames']} | " + " | ".join(dropped) + " |")
                print(row, flush=True)
                lines.append(row)
    command = " ".join(["python -m benchmarks.robot_repeat", *sys.argv[1:]])
    text = (f"Generated by `{command}` on the default study's synthetic results (docs/robot.md says how); do not "
            "edit.\n\n" + "\n".join(lines) + "\n")
    args.out.write_text(text)
    print(text)
    print(json.dumps({"cpu_threads": __import__("torch").get_num_threads(), "numpy": np.__version__}))


if __name__ == "__main__":
    main()
