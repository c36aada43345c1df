"""Faults: `dvc repro` killed with SIGKILL at random points during mask generation, training and alignment, ten
times each, then run again: it finishes, and its outputs are identical to an uninterrupted run's (issue 8).

A throw-away DVC project in a temporary folder drives the stages' real command lines on the tiny world. Between
a kill and the next `dvc repro`, every output is either absent or complete (identical to the reference): the
stages write through temporary files and renames, and DVC records an output only after its stage exited cleanly.
Training resumes from its last per-epoch checkpoint. Slow (several minutes); CI runs it.
"""

from __future__ import annotations

import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from conftest import PROJECT_ROOT
from tiny import TIMING_COLUMNS, TINY

KILLS = 10
R = "results/synthetic"
S = f"{R}/seeds/0"  # the default training seed's artifacts
OUTPUTS = {  # stage -> its one output, compared by `same_output`
    "masks": f"{R}/masks/optflow/fold0.json",
    "train": f"{S}/models/optflow/fold0.pt",
    "align": f"{S}/alignment/optflow-sift_masked.csv",
}
DECLARED = {"masks": f"{R}/masks/optflow", "train": f"{S}/models/optflow", "align": OUTPUTS["align"]}  # dvc.yaml outs


def dvc(project: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(["dvc", *args], cwd=project, capture_output=True, text=True)
    if check:
        assert proc.returncode == 0, f"dvc {' '.join(args)}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def make_project(root: Path) -> Path:
    """A DVC project whose stages are the real ones on the tiny world (optflow masks, 2 training epochs)."""
    project = root / "project"
    project.mkdir()
    dvc(project, "init", "--no-scm", "-q")

    def cmd(stage: str, *extra: str) -> str:
        args = [sys.executable, "-m", f"stages.{stage}", *TINY, f"pipeline.results={project / 'results'}", *extra]
        return f"cd {shlex.quote(str(PROJECT_ROOT))} && {shlex.join(args)}"

    method = "+method=optflow"
    stages = {
        "rectify": {"cmd": cmd("rectify"), "outs": [f"{R}/rectified"]},
        "masks": {"cmd": cmd("generate_masks", method), "deps": [f"{R}/rectified"], "outs": [DECLARED["masks"]]},
        "train": {"cmd": cmd("train", method, "train.epochs=2"), "deps": [f"{R}/rectified", f"{R}/masks/optflow"],
                  "outs": [DECLARED["train"]]},
        "infer": {"cmd": cmd("infer", method), "deps": [f"{R}/rectified", f"{S}/models/optflow"],
                  "outs": [f"{S}/detections/optflow"]},
        "align": {"cmd": cmd("align", method, "+aligner=sift_masked"),
                  "deps": [f"{R}/rectified", f"{S}/detections/optflow"], "outs": [DECLARED["align"]]},
    }
    (project / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}, sort_keys=False))
    return project


def forget(project: Path, stage: str) -> None:
    """Make DVC forget that ``stage`` ever ran: drop its dvc.lock entry, its output and DVC's caches (the run
    cache included), so the next `dvc repro` must run it."""
    lock_path = project / "dvc.lock"
    lock = yaml.safe_load(lock_path.read_text())
    lock["stages"].pop(stage, None)
    lock_path.write_text(yaml.safe_dump(lock, sort_keys=False))
    shutil.rmtree(project / ".dvc" / "cache", ignore_errors=True)
    out = project / DECLARED[stage]
    if out.is_dir():
        shutil.rmtree(out)
    out.unlink(missing_ok=True)


def snapshot(path: Path):
    """What must be identical between runs: mask bytes, model weights, alignment columns other than timings."""
    if path.suffix == ".json":
        return path.read_bytes()
    if path.suffix == ".pt":
        return torch.load(path, weights_only=True)
    return pd.read_csv(path).drop(columns=TIMING_COLUMNS)


def same_output(a, b) -> bool:
    if isinstance(a, bytes):
        return a == b
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    return a.equals(b)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The project after one uninterrupted `dvc repro`, the reference outputs and each stage's duration."""
    project = make_project(tmp_path_factory.mktemp("faults"))
    durations = {}
    for stage in ("rectify", "masks", "train", "infer", "align"):
        start = time.perf_counter()
        dvc(project, "repro", "-s", stage)
        durations[stage] = time.perf_counter() - start
    return project, {s: snapshot(project / p) for s, p in OUTPUTS.items()}, durations


@pytest.mark.slow
@pytest.mark.parametrize("stage", ["masks", "train", "align"])
def test_sigkill_then_repro_gives_the_uninterrupted_outputs(reference, stage):
    project, expected, durations = reference
    rng = np.random.default_rng(sorted(OUTPUTS).index(stage))
    resumed = lock_restored = 0
    for kill in range(KILLS):
        # a run of the stage that has never finished: DVC has no record of it and no cached output to restore
        forget(project, stage)
        committed_lock = (project / "dvc.lock").read_bytes()  # what git holds in a real project
        proc = subprocess.Popen(["dvc", "repro", "-s", stage], cwd=project, start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.1, 0.95) * durations[stage])
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        out = project / OUTPUTS[stage]
        if out.exists():  # never half-written: what is there is the complete, correct artifact
            assert same_output(snapshot(out), expected[stage]), f"kill {kill}: partial {out.name} left behind"
        again = dvc(project, "repro", check=False)
        if again.returncode != 0 and "dvc.lock' validation failed" in again.stderr:
            # DVC rewrites dvc.lock in place: a kill during that write truncates it. The recovery (README,
            # Faults) is `git checkout dvc.lock`, then `dvc repro`; every output is still checked below.
            (project / "dvc.lock").write_bytes(committed_lock)
            lock_restored += 1
            again = dvc(project, "repro", check=False)
        assert again.returncode == 0, f"kill {kill}: dvc repro failed\n{again.stdout[-2000:]}\n{again.stderr[-2000:]}"
        resumed += "resuming after epoch" in again.stdout
        for name, path in OUTPUTS.items():
            assert same_output(snapshot(project / path), expected[name]), f"kill {kill}: {name} output differs"
        assert "up to date" in dvc(project, "status").stdout.lower() or not dvc(project, "status").stdout.strip()
        # A killed writer's temporary is a hidden sibling (`.<name>.<random>.tmp`), never inside an output; the
        # stage's next run removes it (one that DVC restores from its run cache instead of running may keep it).
        for tmp in (p for p in (project / R).rglob("*") if p.name.endswith(".tmp")):
            assert tmp.name.startswith("."), f"kill {kill}: visible temporary {tmp}"
            assert not any((project / o) in tmp.parents for o in OUTPUTS.values()), f"kill {kill}: {tmp} in an output"
    print(f"{stage}: {KILLS} kills, training resumed {resumed} times, dvc.lock restored {lock_restored} times")
    if stage == "train":
        assert resumed >= 1, "no kill fell after a checkpoint: training never resumed"
