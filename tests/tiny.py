"""A tiny synthetic world and two ways to run a stage on it: in this process (``run_stage_inprocess``: the same
``run(cfg)``, the same one-line error policy, without a Python start and a torch import per call) and through its
real command line (``run_stage``: for what only a process shows, the exit code and what reaches stderr).

Both return an object with ``returncode``, ``stdout`` and ``stderr``, so a test checks either the same way.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from conftest import PROJECT_ROOT

def _flat_overrides(node, prefix: str) -> list[str]:
    """``key=value`` overrides of a YAML mapping's leaves (``null`` for None), keys under ``prefix``."""
    out = []
    for key, value in node.items():
        if isinstance(value, dict):
            out += _flat_overrides(value, f"{prefix}{key}.")
        else:
            out.append(f"{prefix}{key}={'null' if value is None else value}")
    return out


def _conf_overrides(relative: str, prefix: str) -> list[str]:
    """A conf file's own values as overrides (its ``defaults`` and names left out): the tests' world is the one
    ``make smoke`` runs, written once in conf/."""
    import yaml

    node = yaml.safe_load((PROJECT_ROOT / "conf" / relative).read_text())
    node.pop("defaults", None)
    node.pop("name", None)
    node.get("loader", {}).pop("name", None)
    return _flat_overrides(node, prefix)


# The tiny world (conf/dataset/synthetic_tiny.yaml) and the smoke run's short training (conf/experiment/smoke.yaml),
# under the default dataset's name: the tests' results folder is <results>/synthetic.
TINY = [
    "dataset=synthetic",
    *_conf_overrides("dataset/synthetic_tiny.yaml", "dataset."),
    *_conf_overrides("experiment/smoke.yaml", ""),
    # float32 wherever the tests run, whatever the CPU's bfloat16 kernels ("auto" picks bfloat16 only where they are
    # native); bfloat16 is forced in test_detect_train.py, test_detect_infer.py and test_detect_stability.py
    "train.precision=float32",
    "infer.precision=float32",
]
# The shared tiny run (conftest's ``tiny_run``) covers two of the study's mask methods, every aligner for each, and
# the baseline: every stage and every aligner is exercised, at half the cost of all four methods.
TINY_METHODS = ["optflow", "temporal"]
TINY_RUN = [*TINY, f"pipeline.methods=[{','.join(TINY_METHODS)}]"]


def results_overrides(results: Path) -> list[str]:
    """``pipeline.results`` and, beside it, the run's own training checkpoints (never the project's .checkpoints:
    tests that train at once, in two pytest-xdist workers, must not see each other's checkpoints)."""
    results = Path(results)
    return [f"pipeline.results={results}", f"train.checkpoints={results.parent / f'.{results.name}.checkpoints'}"]


def stage_command(name: str, results: Path, *extra: str, flags: tuple[str, ...] = (),
                  world: list[str] = TINY) -> list[str]:
    return [sys.executable, "-m", f"stages.{name}", *flags, *world, *results_overrides(results), *extra]


def run_stage(name: str, results: Path, *extra: str, check: bool = True, flags: tuple[str, ...] = (),
              world: list[str] = TINY) -> subprocess.CompletedProcess:
    """Run ``python -m stages.<name> [flags] <tiny world> [extra]``; with ``check``, fail unless it succeeds."""
    cmd = stage_command(name, results, *extra, flags=flags, world=world)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.run(cmd, cwd=PROJECT_ROOT, capture_output=True, text=True, env=env)
    if check:
        assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


@dataclass
class StageRun:
    """What an in-process stage run left: 0, or 2 with the stage's one error line last on ``stderr`` (as
    ``stages.cli.stage_main`` prints it); what the stage printed."""

    returncode: int
    stdout: str
    stderr: str
    error: str | None = None


def compose_stage_config(overrides: list[str]):
    """The config ``python -m stages.x <overrides>`` composes, with Hydra's own config registered as the command
    line's run registers it: ``stages.cli.component`` composes the other methods and aligners of a run with the
    run's overrides (``HydraConfig.get().overrides.task``), so an in-process run sees the tiny world there too.
    Call inside ``hydra.initialize_config_dir``; returns the task config (without its ``hydra`` node)."""
    from hydra import compose
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        del cfg["hydra"]
    return cfg


@contextlib.contextmanager
def stage_config(overrides: list[str]):
    """``with stage_config([...]) as cfg``: the composed config, Hydra initialised as under the command line;
    afterwards Hydra's global state is as it was (no run's overrides leak into the next test)."""
    from hydra import initialize_config_dir
    from hydra.core.hydra_config import HydraConfig

    from stages.cli import CONFIG_DIR, _normalise_selection_overrides

    saved = HydraConfig.instance().cfg
    try:
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            yield compose_stage_config(_normalise_selection_overrides(list(overrides)))
    finally:
        HydraConfig.instance().cfg = saved


def run_stage_inprocess(name: str, results: Path, *extra: str, check: bool = True,
                        world: list[str] = TINY) -> StageRun:
    """``stages.<name>.run(cfg)`` here, on the tiny world (``world``) with ``extra`` overrides. A handled error
    (``stages.cli.error_line`` gives its line) is returncode 2 with that line last on stderr; with ``check`` the test
    fails on it. Anything else propagates: a bug, whose traceback the test shows."""
    from stages.cli import handled_error, run_checked

    stage = importlib.import_module(f"stages.{name}")
    out, err = io.StringIO(), io.StringIO()
    line = None
    with stage_config([*world, *results_overrides(results), *extra]) as cfg:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            line = handled_error(lambda: run_checked(stage.run, cfg))
            if line is not None:
                print(line, file=sys.stderr)
    run = StageRun(0 if line is None else 2, out.getvalue(), err.getvalue(), line)
    if check:
        assert run.returncode == 0, f"stages.{name} {' '.join(extra)}: {line}\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    return run


def last_line(text: str) -> str:
    lines = [line for line in text.replace("\r", "\n").splitlines() if line.strip()]
    return lines[-1] if lines else ""
