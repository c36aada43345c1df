"""Where the project's own sources live, and the digest of the files that importing some of its modules runs.

The code stage writes these digests for DVC; a stage that keys a cache of its own by its code (navigate's drives)
computes one the same way at run time, so a run by hand after a code edit never reads back what older code made.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from landmarks.artifacts.code_digest import ImportGraph, digest_files

PACKAGES = ("landmarks", "stages")


def search_path(root: Path) -> tuple[Path, Path]:
    """Where the project's ``PACKAGES`` are found under its checkout ``root``: the library in ``src/``, the stages
    at the top."""
    return root / "src", root


def source_digest(modules: Iterable[str], root: Path) -> str:
    """The sha256 of the project files that importing ``modules`` runs, transitively (``ImportGraph.closure``),
    by their paths under ``root`` and their bytes."""
    return digest_files(ImportGraph(search_path(root), PACKAGES).closure(sorted(set(modules))), root)
