"""Issue 33's examples, run as a new user would, with what each prints now: a markdown table.

    python -m benchmarks.hostile_examples [--out hostile_examples.md]

Each example is a real command line (``python -m stages.rectify ...``) on a copy of the bad-input corpus's valid
dataset (tests/corpus/base) with the one change the example names, in a scratch folder; the table shows the exit
code and the last line on stderr (or, for a handled case, what came out). About a minute on 2 cores.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "tests" / "corpus" / "base"


def rectify(root: Path | None, results: Path, *extra: str, env: dict | None = None) -> subprocess.CompletedProcess:
    args = ["dataset=folders", f"pipeline.results={results}", "rectify.width=128", "n_jobs=1", *extra]
    if root is not None:
        args.insert(1, f"dataset.loader.root={root}")
    return subprocess.run([sys.executable, "-m", "stages.rectify", *args], cwd=ROOT, capture_output=True, text=True,
                          env={**os.environ, **(env or {})})


def last_line(proc: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def fresh(scratch: Path, name: str) -> Path:
    dest = scratch / name
    shutil.copytree(BASE, dest)
    return dest


def examples(scratch: Path) -> list[tuple[str, str]]:
    results = scratch / "results"
    rows = []

    def failed(label: str, proc: subprocess.CompletedProcess) -> None:
        traceback = " (with a traceback)" if "Traceback" in proc.stderr else ""
        rows.append((label, f"exit {proc.returncode}{traceback}: `{last_line(proc)}`"))

    failed("`dataset=folders` without `dataset.loader.root`", rectify(None, results))
    failed("`dataset=rosbag` without `dataset.loader.root`",
           subprocess.run([sys.executable, "-m", "stages.rectify", "dataset=rosbag", f"pipeline.results={results}"],
                          cwd=ROOT, capture_output=True, text=True))
    base = fresh(scratch, "base")
    for override in ("n_jobs=abc", "seed=-1", "pipeline.seeds=[0,0]", "pipeline.seeds=[]", "dataset.name=../x"):
        failed(f"`{override}`", rectify(base, results, override))
    locks = sorted(p.name for p in results.rglob(".*.lock")) if results.exists() else []
    rows.append(("a lock left behind by those", ", ".join(locks) or "none"))
    failed("`LANDMARKS_LOCK_WAIT_S=abc`", rectify(base, results, env={"LANDMARKS_LOCK_WAIT_S": "abc"}))

    hot = fresh(scratch, "hot")
    image = cv2.imread(str(hot / "run1" / "2.png"))
    sixteen = image.astype(np.uint16) * 257
    sixteen[0, 0] = 65535
    cv2.imwrite(str(hot / "run1" / "2.png"), sixteen)
    proc = rectify(hot, results)
    out = cv2.imread(str(results / "hot" / "rectified" / "images" / "p002_t001.png"))
    rows.append(("a 16-bit PNG with one hot pixel", f"exit {proc.returncode}; rectified mean {out.mean():.1f} "
                 f"against the 8-bit original's {image.mean():.1f}"))

    wide = fresh(scratch, "wide")
    text = (wide / "ground_truth.csv").read_text().replace("run1,1,5", "run1,1,1000")
    (wide / "ground_truth.csv").write_text(text)
    failed("a ground-truth shift of 1000 px on a 128 px image", rectify(wide, results))

    one = fresh(scratch, "one")
    for t in ("run1", "run2"):
        shutil.rmtree(one / t)
    (one / "times.csv").write_text("traversal,time\nrun0,1650000000\n")
    (one / "ground_truth.csv").write_text("traversal,place,shift_px\nrun0,0,0\nrun0,1,0\nrun0,2,0\n")
    failed("a dataset with one traversal", rectify(one, results))

    cases = fresh(scratch, "cases")
    (cases / "times.csv").write_text("traversal,time,condition\nrun0,1650000000,Night\nrun1,1650007200, night \n"
                                     "run2,1650014400,DAY\n")
    proc = rectify(cases, results)
    with open(results / "cases" / "rectified" / "pairs.csv", newline="") as f:
        conditions = sorted({row["condition"] for row in csv.DictReader(f)})
    rows.append(("condition labels `Night` / ` night ` / `DAY`", f"exit {proc.returncode}; pair conditions "
                 f"{', '.join(conditions)}"))

    changed = results / "base" / "rectified" / "images" / "p001_t002.png"  # an evaluated query
    proc = rectify(base, results)
    img = cv2.imread(str(changed))
    cv2.imwrite(str(changed), cv2.resize(img, (img.shape[1] // 2, img.shape[0] // 2)))
    failed("a rectified image replaced by a resized one, then `align`",
           subprocess.run([sys.executable, "-m", "stages.align", "dataset=folders", f"dataset.loader.root={base}",
                           f"pipeline.results={results}", "+method=none", "+aligner=sift"],
                          cwd=ROOT, capture_output=True, text=True))

    # Ctrl-C while rectify runs (a bigger copy, so it is still running after the start-up)
    big = fresh(scratch, "big")
    for i in range(3, 400):
        for t in ("run0", "run1", "run2"):
            shutil.copyfile(big / t / "0.png", big / t / f"{i}.png")
    cmd = [sys.executable, "-m", "stages.rectify", "dataset=folders", f"dataset.loader.root={big}",
           f"pipeline.results={results}", "n_jobs=1"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE, text=True)
    time.sleep(8)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate()
    traceback = " (with a traceback)" if "Traceback" in err else ""
    rows.append(("Ctrl-C during rectify", f"exit {proc.returncode}{traceback}: `{[ln for ln in err.splitlines() if ln][-1]}`"))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="also write the table to this file")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        rows = examples(Path(scratch))
    table = "| example | what it prints now |\n|---|---|\n" + "".join(
        f"| {a} | {b.replace(scratch, '<scratch>').replace('|', '/')} |\n" for a, b in rows)
    print(table)
    if args.out:
        args.out.write_text(table)


if __name__ == "__main__":
    main()
