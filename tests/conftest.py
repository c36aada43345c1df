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


@pytest.fixture(scope="session")
def tiny(tmp_path_factory) -> Path:
    """Tiny-world results through infer for the optflow method (treat as read-only: copy before changing)."""
    from tiny import run_stage

    results = tmp_path_factory.mktemp("tiny") / "results"
    for name in ("rectify", "generate_masks", "train", "infer"):
        run_stage(name, results, *([] if name == "rectify" else ["+method=optflow"]))
    return results
