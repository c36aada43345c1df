"""Where the project's own sources live, and the digest of the files that importing some of its modules runs.

The code stage writes these digests for DVC; a stage that keys a cache of its own by its code (navigate's drives)
computes one the same way at run time, so a run by hand after a code edit never reads back what older code made.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

from landmarks.artifacts.code_digest import ImportGraph, digest_files

PACKAGES = ("landmarks", "stages")


def search_path(root: Path) -> tuple[Path, Path]:
    """Where the project's ``PACKAGES`` are found under its checkout ``root``: the library in ``src/``, the stages
    at the top."""
    return root / "src", root


def source_digests(modules: Mapping[str, Iterable[str]], root: Path) -> dict[str, str]:
    """For each name, the sha256 of the project files that importing its ``modules`` runs, transitively
    (``ImportGraph.closure``, one graph for all: each file is parsed once), by their paths under ``root`` and their
    bytes."""
    graph = ImportGraph(search_path(root), PACKAGES)
    return {name: digest_files(graph.closure(sorted(set(mods))), root) for name, mods in modules.items()}
