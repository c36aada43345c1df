"""Faults: `dvc repro` killed with SIGKILL during mask generation, training and alignment, then run again: it
finishes, and its outputs are identical to an uninterrupted run's (issue 8).

Each stage is killed at fixed points, each the moment something observable happens (``KILL_POINTS``): training's
progress bar appears in its first epoch (computing, nothing written: the next run starts afresh), its first
per-epoch checkpoint appears (the next run must resume), an output's temporary fills (writing), the output is
published (DVC has not recorded it yet). A kill while masks or alignments compute, before they write, is the
training point's case without the checkpoints; CI leaves it out for time (this file took half of CI's time),
and `benchmarks/fault_soak.py` (random moments, many kills per stage) covers it with the rest.

A throw-away DVC project in a temporary folder drives the stages' real command lines on the tiny world. Between
a kill and the next `dvc repro`, every output is either absent or complete (identical to the reference): the
stages write through temporary files and renames, and DVC records an output only after its stage exited cleanly.
Training resumes from its last per-epoch checkpoint. Slow (a few minutes); CI runs it.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from conftest import PROJECT_ROOT
from tiny import TINY

# stage -> its kill points, in the order a run reaches them (see `reached`)
KILL_POINTS = {
    "masks": ["writing", "published"],
    "train": ["training", "checkpointed", "writing"],
    "align": ["published"],
}
SOAK_KILLS = int(os.environ.get("LANDMARKS_FAULT_SOAK_KILLS", "0"))  # benchmarks/fault_soak.py sets it
# One worker runs this module under pytest-xdist (--dist loadgroup): its reference project is built once.
pytestmark = pytest.mark.xdist_group("faults")
FIRST_EPOCH = re.compile(r"epoch 1/\d+\S*\s.*?\d+/\d+ \[")  # training's bar in its first epoch
CHECKPOINTS = Path(".checkpoints") / "synthetic" / "optflow"  # the train stage's per-epoch checkpoints, in the project
R = "results/synthetic"
S = f"{R}/seeds/0"  # the default training seed's artifacts
OUTPUTS = {  # stage -> its one output, compared by `same_output`
    "masks": f"{R}/masks/optflow/fold0.json",
    "train": f"{S}/models/optflow/fold0.pt",
    "align": f"{S}/alignment/optflow-sift_masked.csv",
}
DECLARED = {"masks": f"{R}/masks/optflow", "train": f"{S}/models/optflow", "align": OUTPUTS["align"]}  # dvc.yaml outs


def dvc(project: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(["dvc", *args], cwd=project, capture_output=True, text=True, check=False)
    if check:
        assert proc.returncode == 0, f"dvc {' '.join(args)}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def make_project(root: Path) -> Path:
    """A DVC project whose stages are the real ones on the tiny world (optflow masks, 2 training epochs)."""
    project = root / "project"
    project.mkdir()
    dvc(project, "init", "--no-scm", "-q")

    def cmd(stage: str, *extra: str) -> str:
        args = [sys.executable, "-m", f"stages.{stage}", *TINY, f"pipeline.results={project / 'results'}",
                f"train.checkpoints={project / CHECKPOINTS.parents[1]}", *extra]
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
    return pd.read_csv(path)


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


def temporaries(project: Path, stage: str) -> list[Path]:
    """The declared output's temporary siblings (``.<name>.<host>.<pid>.<random>.tmp``), a writer's work in progress."""
    out = project / DECLARED[stage]
    return list(out.parent.glob(f".{out.name}.*.tmp")) if out.parent.is_dir() else []


def checkpoints(project: Path) -> dict[str, int]:
    """The training checkpoints there are now (name -> modification time)."""
    folder = project / CHECKPOINTS
    found = folder.glob("fold0-*.pt") if folder.is_dir() else []
    return {p.name: p.stat().st_mtime_ns for p in found if not p.name.startswith(".")}


def reached(point: str, project: Path, stage: str, text: str, old_checkpoints: dict[str, int]) -> bool:
    """Whether a run of ``stage`` has reached kill point ``point``; ``text`` is what `dvc repro` printed so far,
    ``old_checkpoints`` the checkpoints there were before it started (``checkpoints()``)."""
    published = (project / OUTPUTS[stage]).exists()
    if point == "training":
        return bool(FIRST_EPOCH.search(text))
    if point == "writing":  # a file inside the output's temporary folder (or the temporary file itself)
        # the model's temporary lives for milliseconds: a poll that misses it kills at publication instead
        return any(_has_content(t) for t in temporaries(project, stage)) or (stage == "train" and published)
    if point == "checkpointed":  # a checkpoint this run wrote
        try:
            return any(old_checkpoints.get(name) != mtime for name, mtime in checkpoints(project).items())
        except OSError:  # removed meanwhile
            return False
    if point == "published":
        return published
    raise ValueError(point)


def _has_content(tmp: Path) -> bool:
    try:
        return tmp.is_file() or any(tmp.iterdir())
    except OSError:  # renamed into place meanwhile
        return False


def start_repro(project: Path, stage: str) -> tuple[subprocess.Popen, list[str]]:
    """`dvc repro -s stage` in its own process group; what it prints (the stage's output with it) is collected."""
    proc = subprocess.Popen(["dvc", "repro", "-s", stage], cwd=project, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    chunks: list[str] = []

    def read() -> None:
        while chunk := proc.stdout.read1(4096):
            chunks.append(chunk.decode(errors="replace"))

    threading.Thread(target=read, daemon=True).start()
    return proc, chunks


def kill_at(project: Path, stage: str, point: str) -> bool:
    """Kill `dvc repro -s stage` (all of its processes) the moment it reaches ``point``; False if it finished first."""
    old = checkpoints(project)
    proc, chunks = start_repro(project, stage)
    while proc.poll() is None:
        if reached(point, project, stage, "".join(chunks), old):
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            return True
        time.sleep(0.002)
    return False


def kill_after(project: Path, stage: str, seconds: float) -> bool:
    proc, _ = start_repro(project, stage)
    time.sleep(seconds)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    return True


def kill_then_repro(project: Path, expected: dict, stage: str, label: str, kill) -> dict[str, bool]:
    """One fault: a never-finished run of ``stage`` killed by ``kill()``, then `dvc repro`; every check of the
    recovery. Returns whether training resumed and whether dvc.lock had to be restored."""
    # a run of the stage that has never finished: DVC has no record of it and no cached output to restore
    forget(project, stage)
    committed_lock = (project / "dvc.lock").read_bytes()  # what git holds in a real project
    old_checkpoints = checkpoints(project)
    killed = kill()
    left_checkpoint = any(old_checkpoints.get(n) != t for n, t in checkpoints(project).items())
    out = project / OUTPUTS[stage]
    if out.exists():  # never half-written: what is there is the complete, correct artifact
        assert same_output(snapshot(out), expected[stage]), f"{label}: partial {out.name} left behind"
    again = dvc(project, "repro", check=False)
    lock_restored = False
    if again.returncode != 0 and "dvc.lock' validation failed" in again.stderr:
        # DVC rewrites dvc.lock in place: a kill during that write truncates it. The recovery (README,
        # Faults) is `git checkout dvc.lock`, then `dvc repro`; every output is still checked below.
        (project / "dvc.lock").write_bytes(committed_lock)
        lock_restored = True
        again = dvc(project, "repro", check=False)
    assert again.returncode == 0, f"{label}: dvc repro failed\n{again.stdout[-2000:]}\n{again.stderr[-2000:]}"
    for name, path in OUTPUTS.items():
        assert same_output(snapshot(project / path), expected[name]), f"{label}: {name} output differs"
    status = dvc(project, "status").stdout
    assert "up to date" in status.lower() or not status.strip(), f"{label}: dvc status after the repro\n{status}"
    # A killed writer's temporary is a hidden sibling (`.<name>.<random>.tmp`), never inside an output; the
    # stage's next run removes it (one that DVC restores from its run cache instead of running may keep it).
    for tmp in (p for p in (project / R).rglob("*") if p.name.endswith(".tmp")):
        assert tmp.name.startswith("."), f"{label}: visible temporary {tmp}"
        assert not any((project / o) in tmp.parents for o in OUTPUTS.values()), f"{label}: {tmp} in an output"
    resumed = "resuming after epoch" in again.stdout
    # a checkpoint is what a resume starts from: training resumes exactly when the kill left one behind
    assert resumed == left_checkpoint, f"{label}: resumed {resumed}, a checkpoint left behind {left_checkpoint}"
    return {"killed": killed, "resumed": resumed, "lock_restored": lock_restored}


@pytest.mark.slow
@pytest.mark.parametrize("stage", list(KILL_POINTS))
def test_sigkill_then_repro_gives_the_uninterrupted_outputs(reference, stage):
    project, expected, _ = reference
    for point in KILL_POINTS[stage]:
        got = kill_then_repro(project, expected, stage, f"{stage} killed when {point}",
                              lambda point=point: kill_at(project, stage, point))
        assert got["killed"], f"{stage} finished before it was {point}: the kill point is never reached"
        if point in ("training", "checkpointed"):  # before the first checkpoint: from the start; after: resumed
            assert got["resumed"] == (point == "checkpointed"), f"{stage} killed when {point}: resumed {got['resumed']}"
        print(f"{stage} killed when {point}: resumed {got['resumed']}, dvc.lock restored {got['lock_restored']}")


@pytest.mark.skipif(not SOAK_KILLS, reason="the long randomized version: benchmarks/fault_soak.py")
@pytest.mark.parametrize("stage", list(KILL_POINTS))
def test_sigkill_at_random_moments(reference, stage):
    """SOAK_KILLS kills at random moments of the stage's uninterrupted duration (seeded per stage)."""
    project, expected, durations = reference
    rng = np.random.default_rng(sorted(OUTPUTS).index(stage))
    resumed = lock_restored = 0
    for kill in range(SOAK_KILLS):
        delay = rng.uniform(0.1, 0.95) * durations[stage]
        got = kill_then_repro(project, expected, stage, f"{stage} kill {kill} after {delay:.1f} s",
                              lambda delay=delay: kill_after(project, stage, delay))
        resumed += got["resumed"]
        lock_restored += got["lock_restored"]
    print(f"SOAK {stage}: {SOAK_KILLS} kills, training resumed {resumed} times, dvc.lock restored {lock_restored} times")
    if stage == "train":
        assert resumed >= 1, "no kill fell after a checkpoint: training never resumed"
