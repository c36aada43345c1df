"""Comparing runs with DVC experiments (issue 6) and running them from DVC's queue with two workers (issue 8):
`dvc exp run -S`, `dvc exp show`, `dvc params diff`, `dvc metrics diff`, `dvc plots diff`, `dvc queue start -j 2`,
on a throw-away git + DVC project whose stages are the real align and score stages on the tiny world."""

from __future__ import annotations

import json
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import PROJECT_ROOT
from tiny import TINY

R = "results/synthetic"


def sh(project: Path, *args: str) -> str:
    proc = subprocess.run(list(args), cwd=project, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(args)}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def make_project(root: Path, tiny: Path) -> Path:
    project = root / "project"
    project.mkdir()
    sh(project, "git", "init", "-q")
    sh(project, "git", "config", "user.email", "ci@example.org")
    sh(project, "git", "config", "user.name", "ci")
    sh(project, "dvc", "init", "-q")
    for part in ("rectified",):
        shutil.copytree(tiny / "synthetic" / part, project / R / part)

    def cmd(stage: str, *extra: str) -> str:
        # results relative to the stage's workspace, which is a temporary copy for queued experiments
        args = shlex.join([sys.executable, "-m", f"stages.{stage}", *TINY, *extra])
        return f'RESULTS="$(pwd)/results" && cd {shlex.quote(str(PROJECT_ROOT))} && {args} pipeline.results="$RESULTS"'

    stages = {
        # the SIFT baseline: on the tiny world its estimates move with the vertical matching limit (a landmark
        # aligner's do not: the tiny detectors decide no pair, whatever the setting)
        "align": {"cmd": cmd("align", "+method=none", "+aligner=sift", "aligner.impl.max_dy_px=${sift.max_dy_px}"),
                  "deps": [f"{R}/rectified"],
                  "params": ["sift.max_dy_px"],
                  "outs": [f"{R}/alignment/none-sift.csv", f"{R}/timing/align/none-sift.csv"]},
        # score checks each alignment against the aligner settings it composes: the same override as align's
        "score": {"cmd": cmd("score", "+method=none", "+aligner=sift", "aligner.impl.max_dy_px=${sift.max_dy_px}"),
                  "deps": [f"{R}/alignment"],
                  "params": ["sift.max_dy_px"],
                  "metrics": [{f"{R}/scores.json": {"cache": False}}],
                  "outs": [{f"{R}/timings.json": {"cache": False}}],
                  "plots": [{f"{R}/cdf.csv": {"cache": False, "x": "error_px", "y": "cdf"}}]},
    }
    (project / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}, sort_keys=False))
    (project / "params.yaml").write_text("sift:\n  max_dy_px: 30.0\n")
    sh(project, "dvc", "add", "-q", f"{R}/rectified")
    sh(project, "dvc", "repro", "-q")
    sh(project, "git", "add", "-A")
    sh(project, "git", "commit", "-q", "-m", "baseline")
    return project


@pytest.mark.slow
def test_experiments_compare_and_queue(tiny, tmp_path):
    project = make_project(tmp_path, tiny)
    # one experiment in the workspace, with one value changed
    sh(project, "dvc", "exp", "run", "-n", "narrow", "-S", "sift.max_dy_px=2")
    params = json.loads(sh(project, "dvc", "params", "diff", "--json"))
    change = params["params.yaml"]["sift.max_dy_px"]
    assert (change["old"], change["new"]) == (30.0, 2.0)
    metrics = json.loads(sh(project, "dvc", "metrics", "diff", "--json"))
    # the estimates moved with the narrower matching band (scores.json holds no seconds: a difference is a score's)
    assert "none-sift.mean_error_px" in metrics[f"{R}/scores.json"], metrics
    plots = sh(project, "dvc", "plots", "diff", "HEAD", "-o", str(tmp_path / "plots"))
    assert (tmp_path / "plots" / "index.html").is_file(), plots
    # two more from the queue, two workers; then every experiment side by side
    sh(project, "dvc", "exp", "run", "--queue", "-S", "sift.max_dy_px=10,60")
    sh(project, "dvc", "queue", "start", "-j", "2")
    sh(project, "dvc", "exp", "run", "--run-all")  # waits for the queue to drain (a no-op once it is empty)
    shown = json.loads(sh(project, "dvc", "exp", "show", "--json"))
    slacks, scored = set(), 0

    def walk(node):
        nonlocal scored
        if isinstance(node, dict):
            if "max_dy_px" in node:
                slacks.add(float(node["max_dy_px"]))
            scored += f"{R}/scores.json" in node
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(shown)
    assert {30.0, 2.0, 10.0, 60.0} <= slacks, slacks
    assert scored >= 4  # every experiment has its scores
