"""The failing-repeat flag on a real recording: stromovka's winter drive repeated against its summer map.

    python -m benchmarks.robot_flag_real [--combinations none-sift none-aliked] [key=value ...]

Needs stromovka rectified (``python -m stages.rectify dataset=stromovka``; ``../shared/data``), found where the
configuration (``dataset=stromovka`` with the ``key=value`` overrides) puts it. For each combination it

1. teaches the summer traversal (0) as a route map with ``python -m stages.teach``;
2. writes the winter traversal (1) as an image folder of the folders format, one frame per place in path order,
   and its ground truth against the summer map (the dataset's own shifts, in the folder images' pixels);
3. repeats it with ``landmarks-repeat`` (offline), once per flag calibration (``--calibration``: the pooled or the
   per-place threshold): the flag sees only the votes, the ground truth scores the frames
   afterwards, so the table says whether the flagged frames are the bad ones;
4. repeats it once more as a robot that lost its place (each frame shown at the place ``LOST_PLACES`` further on).

Prints one markdown table and writes it to ``docs/robot_flag_real.md`` (generated: do not edit). Under a minute for
SIFT on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks import add_overrides, parse_args

ROOT = Path(__file__).resolve().parent.parent
TEACH, REPEAT = 0, 1  # stromovka's traversals: summer, winter
LOST_PLACES = 15
CALIBRATIONS = ("pooled", "per-place")  # landmarks-repeat --calibration


def write_recording(rect, folder: Path, lost_places: int = 0) -> Path | None:
    """The repeat traversal as ``folder/<traversal>/<k>.png`` (the rectified images, path order); with
    ``lost_places`` each frame is the image of the place that many further on. Returns the ground truth file (None
    when lost): the pairs' shifts (repeat minus map, evaluation pixels) in the written images' pixels."""
    import cv2

    records = sorted((r for r in rect.records if r.traversal == REPEAT), key=lambda r: r.place)
    n = len(records)
    name = "winter_lost" if lost_places else "winter"
    (folder / name).mkdir(parents=True)
    for k in range(n):
        image = rect.image(records[(k + lost_places) % n].image_id)
        cv2.imwrite(str(folder / name / f"{k}.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if lost_places:
        return None
    eval_per_image_px = float(rect.meta["eval_width"]) / float(rect.meta["working_size"][0])
    gt = {rect.record_by_id[p.query_id].place: p.gt_px / eval_per_image_px for p in rect.pairs
          if rect.record_by_id[p.map_id].traversal == TEACH and rect.record_by_id[p.query_id].traversal == REPEAT}
    rows = [f"{name},{k},{gt[r.place]!r}" for k, r in enumerate(records) if r.place in gt]
    path = folder / "ground_truth.csv"
    path.write_text("traversal,place,shift_px\n" + "\n".join(rows) + "\n")
    return path


def repeat(map_path: Path, recording: Path, gt: Path | None, out: Path, calibration: str) -> tuple[pd.DataFrame, dict]:
    """``landmarks-repeat`` offline with the flag's ``calibration``: its frames.csv and summary.json."""
    cmd = [sys.executable, "-m", "landmarks.robot.cli", str(map_path), str(recording), "--out", str(out),
           "--calibration", calibration, *(["--ground-truth", str(gt)] if gt else [])]
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True)
    return pd.read_csv(out / "frames.csv"), json.loads((out / "summary.json").read_text())


def mean(values: np.ndarray) -> str:
    return f"{values.mean():.2f}" if values.size else "-"


def share_over_10px(values: np.ndarray) -> str:
    return f"{np.mean(values > 10):.0%}" if values.size else "-"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--combinations", nargs="+", default=["none-sift", "none-aliked"])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "robot_flag_real.md")
    add_overrides(p)
    args = parse_args(p)
    from omegaconf import OmegaConf

    from landmarks.artifacts.rectified import Rectified
    from landmarks.evaluate.settings import ScoreSettings
    from stages.cli import compose_config, layout_of

    with compose_config(["dataset=stromovka", *args.overrides]) as cfg:
        rect = Rectified.open(layout_of(cfg).rectified)
        failure_px = ScoreSettings.from_dict(OmegaConf.to_container(cfg.score, resolve=True)).threshold_at(
            float(rect.meta["eval_width"]))
    header = ("| combination | calibration | frames | support threshold (votes; per place: the median) | "
              "median votes: good / lost | flagged: good / lost | mean error px: flagged / not | "
              f"> 10 px: flagged / not | failures (> {failure_px:g} px) flagged |")
    lines = [header,
             "|---" * 9 + "|"]
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        gt = write_recording(rect, scratch)
        write_recording(rect, scratch, lost_places=LOST_PLACES)
        for combination in args.combinations:
            method, aligner = combination.split("-", 1)
            map_path = scratch / f"{combination}.routemap"
            subprocess.run([sys.executable, "-m", "stages.teach", "dataset=stromovka", f"+method={method}",
                            f"+aligner={aligner}", f"teach.traversal={TEACH}", f"teach.out={map_path}",
                            *args.overrides], cwd=ROOT, check=True, capture_output=True, text=True)
            for calibration in CALIBRATIONS:
                good, summary = repeat(map_path, scratch / "winter", gt, scratch / f"{combination}_good", calibration)
                lost, _ = repeat(map_path, scratch / "winter_lost", None, scratch / f"{combination}_lost", calibration)
                flagged, error = good["flagged"].to_numpy(bool), good["error_px"].to_numpy(float)

                failures = error > failure_px
                row = (f"| {combination} | {calibration} | {len(good)} | {summary['support_threshold']:.1f} | "
                       f"{good['votes'].median():.0f} / {lost['votes'].median():.0f} | "
                       f"{flagged.sum()} / {int(lost['flagged'].sum())} | "
                       f"{mean(error[flagged])} / {mean(error[~flagged])} | {share_over_10px(error[flagged])} / "
                       f"{share_over_10px(error[~flagged])} | {int((failures & flagged).sum())} of "
                       f"{int(failures.sum())} |")
                print(row, flush=True)
                lines.append(row)
    command = " ".join(["python -m benchmarks.robot_flag_real", *sys.argv[1:]])
    args.out.write_text(f"Generated by `{command}` on stromovka (docs/robot.md says how); do not edit.\n\n"
                        + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
