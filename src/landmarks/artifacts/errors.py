"""The one error an artifact reader or writer raises: the stages print it as one line and exit with code 2."""

from __future__ import annotations

from pathlib import Path

from landmarks.data.records import DataError


class ArtifactError(DataError):
    """An artifact is missing, damaged, made from other inputs, or being written by another run."""


def require(path: Path, produced_by: str) -> Path:
    """``path`` if it exists; otherwise one line naming it and the command that makes it."""
    if not path.exists():
        raise ArtifactError(f"{path}: missing; run `{produced_by}` first (or `dvc repro`)")
    return path
