"""The one error an artifact reader or writer raises: the stages print it as one line and exit with code 2."""

from __future__ import annotations

from pathlib import Path

from landmarks.data.records import DataError


class ArtifactError(DataError):
    """An artifact is missing, damaged, made from other inputs, or being written by another run."""


def require(path: Path, produced_by: str, dvc: bool = True) -> Path:
    """``path`` if it exists; otherwise one line naming it and the command that makes it (and, with ``dvc``,
    ``dvc repro``: only where the pipeline's datasets, methods and seeds hold the artifact)."""
    if not path.exists():
        raise ArtifactError(f"{path}: missing; run `{produced_by}` first" + (" (or `dvc repro`)" if dvc else ""))
    return path
