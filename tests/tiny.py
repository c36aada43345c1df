"""A tiny synthetic world and the stages' real command lines, for the end-to-end and fault tests."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from conftest import PROJECT_ROOT

TINY = [
    "dataset=synthetic",
    "dataset.loader.n_places=6",
    "dataset.loader.n_traversals=5",
    "dataset.loader.width=320",
    "dataset.loader.height=160",
    "dataset.split.n_eval_traversals=1",
    "dataset.max_train_images=10",
    "rectify.width=320",
    "train.epochs=1",
    "train.warmup_iters=2",
    "model.weights=null",
    "n_jobs=1",
]
TIMING_COLUMNS = ["detect_s", "match_s", "seconds", "map_s"]


def stage_command(name: str, results: Path, *extra: str, flags: tuple[str, ...] = ()) -> list[str]:
    return [sys.executable, "-m", f"stages.{name}", *flags, *TINY, f"pipeline.results={results}", *extra]


def run_stage(name: str, results: Path, *extra: str, check: bool = True,
              flags: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    """Run ``python -m stages.<name> [flags] <tiny world> [extra]``; with ``check``, fail unless it succeeds."""
    cmd = stage_command(name, results, *extra, flags=flags)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.run(cmd, cwd=PROJECT_ROOT, capture_output=True, text=True, env=env)
    if check:
        assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def last_line(text: str) -> str:
    lines = [line for line in text.replace("\r", "\n").splitlines() if line.strip()]
    return lines[-1] if lines else ""
