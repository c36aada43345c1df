"""Shared fixtures. Tests that need ../shared/data skip with a reason where it is absent, and fail in CI."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parent.parent
SHARED_DATA = PROJECT_ROOT.parent / "shared" / "data"


def _in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


def require_shared(name: str) -> Path:
    path = SHARED_DATA / name
    if not path.is_dir():
        if _in_ci():
            pytest.fail(f"{path} is required in CI (CI=true) but missing")
        pytest.skip(f"real dataset {name!r} not available at {path}")
    return path


@pytest.fixture(scope="session")
def planetarium_root() -> Path:
    return require_shared("planetarium")


@pytest.fixture(scope="session")
def stromovka_root() -> Path:
    return require_shared("stromovka")


TINY_RUN_STAGES = ("rectify", "generate_masks", "train", "collect_metrics", "infer", "align", "score", "report")


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """The whole pipeline once, in this process, on the tiny world with two mask methods (``tiny.TINY_METHODS``):
    rectify, masks, training, metrics, inference, every aligner for both methods plus the baseline, scores, report.
    Read-only: a test that changes it works on a copy (``shutil.copytree(tiny_run, tmp_path / "results")``)."""
    from tiny import TINY_RUN, run_stage_inprocess

    results = tmp_path_factory.mktemp("tiny_run") / "results"
    for name in TINY_RUN_STAGES:
        run_stage_inprocess(name, results, world=TINY_RUN)
    return results


@pytest.fixture(scope="session")
def tiny(tiny_run) -> Path:
    """The tiny run, for tests that need results through inference (optflow's masks, model and detections)."""
    return tiny_run
