"""Does a taught map that learns from its repeats align held-out repeats better? Measured on the synthetic world.

    python -m benchmarks.robot_map_learning [--combinations none-sift none-aliked] [--runs 2 6 18] [key=value ...]

Needs the default study's synthetic results (rectify). For each combination and teach run (Sunday 10:00, day;
Saturday 22:00, night) it teaches the map with ``python -m stages.teach``, then learns it from K of the world's
other training traversals (spread evenly in time; the evaluation traversals never), each one repeat run of the
whole path (``landmarks.navigation.map_learning.learn_from_repeats``: keep the map features those runs re-found in
at least ``min_refound`` of them and under ``min_conditions`` conditions, the persistent method's settings in
conf/method/persistent.yaml, its ``inlier_px``, given at 640 wide, scaled to the map images' width). It aligns
every frame of the 8 held-out traversals (480 frames) with the full map and with each learned one, and scores them
against the world's ground truth: mean and median error, failures, on the frames of the teach run's own condition
and of the other.

Prints one markdown table and writes it to ``docs/robot_map_learning.md`` (generated: do not edit).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from benchmarks import add_overrides, parse_args

ROOT = Path(__file__).resolve().parent.parent
TEACH_RUNS = (("day (Sunday 10:00)", 15), ("night (Saturday 22:00)", 9))


def teach(combination: str, traversal: int, out: Path, overrides: list[str]) -> None:
    method, aligner = combination.split("-", 1)
    subprocess.run([sys.executable, "-m", "stages.teach", "dataset=synthetic", f"+method={method}",
                    f"+aligner={aligner}", f"teach.traversal={traversal}", f"teach.out={out}", *overrides],
                   cwd=ROOT, check=True, capture_output=True, text=True)


def run_views(rect, traversal: int, key_of_place: dict[int, str]) -> dict[str, np.ndarray]:
    """One run of the path: place key -> that traversal's view of the place (evaluation resolution)."""
    return {key_of_place[r.place]: rect.eval_image(r.image_id) for r in rect.records
            if r.traversal == traversal and r.place in key_of_place}


def score(errors: np.ndarray, failure_px: float) -> str:
    if not errors.size:
        return "-"
    return f"{errors.mean():.2f} / {np.median(errors):.2f}, {np.mean(errors > failure_px):.1%}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--combinations", nargs="+", default=["none-sift", "none-aliked"])
    p.add_argument("--runs", nargs="+", type=int, default=[2, 6, 18], help="how many runs the map learns from")
    p.add_argument("--min-kept", type=int, default=20, help="a place keeping fewer features stays as taught")
    p.add_argument("--min-refound", type=float, default=None, help="default: conf/method/persistent.yaml's")
    p.add_argument("--min-conditions", type=int, default=None, help="default: conf/method/persistent.yaml's")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "robot_map_learning.md")
    add_overrides(p)
    args = parse_args(p)
    from omegaconf import OmegaConf

    from landmarks.align.base import repeat
    from landmarks.artifacts.rectified import Rectified
    from landmarks.evaluate.settings import ScoreSettings
    from landmarks.masks.base import scale_length
    from landmarks.navigation.map_learning import LearningRule, learn_from_repeats
    from landmarks.navigation.route_map import RouteMap
    from stages.cli import compose_config, layout_of

    with compose_config(["dataset=synthetic", "+method=persistent", *args.overrides]) as cfg:
        rect = Rectified.open(layout_of(cfg).rectified)
        eval_width = float(rect.meta["eval_width"])
        failure_px = ScoreSettings.from_dict(OmegaConf.to_container(cfg.score, resolve=True)).threshold_at(eval_width)
        impl = cfg.method.impl
        rule = LearningRule(inlier_px=scale_length(float(impl.inlier_px), int(eval_width)),
                            min_votes=int(impl.min_pair_votes),
                            min_refound=float(impl.min_refound if args.min_refound is None else args.min_refound),
                            min_conditions=int(impl.min_conditions if args.min_conditions is None
                                               else args.min_conditions), min_kept=args.min_kept)
    held_out = sorted({rect.record_by_id[p.query_id].traversal for p in rect.eval_pairs})
    training = sorted({r.traversal for r in rect.records} - set(held_out))
    condition = {r.traversal: r.condition for r in rect.records}
    gt = {(rect.record_by_id[p.query_id].traversal, rect.record_by_id[p.query_id].place): p.gt_px for p in rect.pairs}
    kept_rule = (f"Kept: a map feature re-found in at least {rule.min_refound:g} of the runs (one at least) and "
                 f"under {rule.min_conditions} conditions (the map's own included), as an inlier within "
                 f"{rule.inlier_px:g} px of a pair vote of {rule.min_votes} votes or more; a place keeping fewer than "
                 f"{rule.min_kept} stays as taught. Failures: error over {failure_px:g} px.")
    header = ("| combination | teach | runs learned from | features kept | mean / median px, failures: same "
              "condition | other condition | all |")
    lines = [kept_rule, "", header, "|---" * 7 + "|"]
    with tempfile.TemporaryDirectory() as scratch:
        for combination in args.combinations:
            for teach_name, teach_trav in TEACH_RUNS:
                map_path = Path(scratch) / f"{combination}_{teach_trav}.routemap"
                teach(combination, teach_trav, map_path, args.overrides)
                route = RouteMap.load(map_path)
                key_of_place = {rect.record_by_id[p.key].place: p.key for p in route.places}
                frames = [(t, r.place, rect.eval_image(r.image_id)) for t in held_out for r in rect.records
                          if r.traversal == t and r.place in key_of_place]
                others = [t for t in training if t != teach_trav]
                views = {t: run_views(rect, t, key_of_place) for t in others}  # read once for every run count
                maps = [("none (as taught)", route, 1.0)]
                for k in args.runs:
                    chosen = [others[i] for i in np.unique(np.linspace(0, len(others) - 1, min(k, len(others)))
                                                           .round().astype(int))]
                    learned = learn_from_repeats(route, [views[t] for t in chosen],
                                                 [condition[t] for t in chosen], condition[teach_trav], rule)
                    maps.append((f"{len(chosen)} ({', '.join(sorted({str(condition[t]) for t in chosen}))})",
                                 learned.route, learned.kept_fraction))
                for name, m, kept in maps:
                    same, other = [], []
                    for t, place, image in frames:
                        key = key_of_place[place]
                        a = repeat(m.aligner, m.taught[key], image, None)
                        error = abs(a.shift_px - (gt[(t, place)] - gt.get((teach_trav, place), 0.0)))
                        (same if condition[t] == condition[teach_trav] else other).append(error)
                    same, other = np.asarray(same), np.asarray(other)
                    row = (f"| {combination} | {teach_name} | {name} | {kept:.0%} | {score(same, failure_px)} | "
                           f"{score(other, failure_px)} | {score(np.concatenate([same, other]), failure_px)} |")
                    print(row, flush=True)
                    lines.append(row)
    command = " ".join(["python -m benchmarks.robot_map_learning", *sys.argv[1:]])
    args.out.write_text(f"Generated by `{command}` on the default study's synthetic results (docs/robot.md says "
                        "how); do not edit.\n\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
