"""What code a stage runs, and one digest of it: the cache's grain is the plug-in (an aligner, a mask method).

DVC hashes whole folders, so a new aligner file would re-run every align stage. Instead each stage depends on a
small digest file per stage (and per plug-in) that holds the sha256 of exactly the project files it runs: the
stage's module and what it imports, transitively (found in the source, not by importing it), plus the modules
that its configuration's ``_target_`` entries name and what they import. A file outside that closure can change
without changing the digest, so the stage stays cached.
"""

from __future__ import annotations

import ast
import hashlib
from collections.abc import Iterable
from pathlib import Path


def module_file(name: str, search_path: Iterable[Path]) -> Path | None:
    """The source file of dotted module ``name`` (``a/b.py`` or ``a/b/__init__.py``) on ``search_path``, or None."""
    for root in search_path:
        base = Path(root, *name.split("."))
        for path in (base.with_suffix(".py"), base / "__init__.py"):
            if path.is_file():
                return path
    return None


class ImportGraph:
    """The project's import graph among the top-level ``packages`` found on ``search_path``, each file parsed
    once however many closures ask for it."""

    def __init__(self, search_path: Iterable[Path], packages: Iterable[str]):
        self.search_path, self.packages = list(search_path), set(packages)
        self._edges: dict[Path, list[str]] = {}

    def ours(self, name: str) -> bool:
        return name.split(".")[0] in self.packages

    def _imports(self, path: Path) -> list[str]:
        """The project modules ``path`` imports, anywhere in the file (inside functions too)."""
        if path not in self._edges:
            found = []
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
                if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and self.ours(node.module):
                    found.append(node.module)
                    found += [f"{node.module}.{a.name}" for a in node.names
                              if module_file(f"{node.module}.{a.name}", self.search_path)]
                elif isinstance(node, ast.Import):
                    found += [a.name for a in node.names if self.ours(a.name)]
            self._edges[path] = found
        return self._edges[path]

    def closure(self, modules: Iterable[str]) -> set[Path]:
        """The files that importing ``modules`` runs, transitively: each imported module's file (``from a.b import
        c`` counts ``a/b/c.py`` when ``c`` is a module) and the ``__init__`` of every package on the way
        (importing ``a.b.c`` runs ``a/__init__.py`` and ``a/b/__init__.py``). Relative imports are not used in
        this project and are not followed."""
        seen: set[str] = set()
        todo = [m for m in modules if self.ours(m)]
        files: set[Path] = set()
        while todo:
            name = todo.pop()
            if name in seen:
                continue
            seen.add(name)
            parts = name.split(".")
            todo += [".".join(parts[:i]) for i in range(1, len(parts))]
            path = module_file(name, self.search_path)
            if path is not None:
                files.add(path)
                todo += self._imports(path)
        return files


def imported_files(modules: Iterable[str], search_path: Iterable[Path], packages: Iterable[str]) -> set[Path]:
    """``ImportGraph(search_path, packages).closure(modules)``: the files importing ``modules`` runs."""
    return ImportGraph(search_path, packages).closure(modules)


def target_modules(node) -> set[str]:
    """The modules that every ``_target_`` in a plain (resolved) config container names: ``a.b.C`` -> ``a.b``."""
    if isinstance(node, dict):
        found = {node["_target_"].rsplit(".", 1)[0]} if isinstance(node.get("_target_"), str) else set()
        for value in node.values():
            found |= target_modules(value)
        return found
    if isinstance(node, list):
        return set().union(*(target_modules(v) for v in node)) if node else set()
    return set()


def sha256_file(path) -> str:
    """sha256 of one file's bytes, read in blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def digest_files(files: Iterable[Path], root: Path) -> str:
    """sha256 over the files' paths relative to ``root`` and their bytes, in path order: the same files with the
    same contents give the same digest on any machine and in any checkout folder."""
    h = hashlib.sha256()
    for path in sorted(files, key=lambda p: p.relative_to(root).as_posix()):
        data = path.read_bytes()
        h.update(f"{path.relative_to(root).as_posix()}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()
