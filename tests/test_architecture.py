"""The library's rooms import only down one list, and a package's ``__init__`` loads none of its plug-ins."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

LIBRARY = Path(__file__).resolve().parents[1] / "src" / "landmarks"

# Top to bottom: a room may import the rooms below it. ``viz`` (drawing only) may be called by anyone and imports
# no room; ``types`` (the leaf dataclasses) imports none either.
ROOMS = ["robot", "realtime", "navigation", "evaluate", "align", "detect", "masks", "artifacts", "data", "types"]
ANYONE_MAY_CALL = {"viz"}
SAME_FLOOR = {("realtime", "navigation")}  # the robot's side: the profile drives the navigation's aligners


def _imports(path: Path) -> list[tuple[str, int]]:
    """Every ``landmarks.<room>`` a file imports (at any depth of the file), with its line."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        names = [node.module] if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 else (
            [a.name for a in node.names] if isinstance(node, ast.Import) else [])
        found += [(n.split(".")[1], node.lineno) for n in names if n.startswith("landmarks.") and n.count(".") >= 1]
    return found


def test_every_room_is_listed():
    rooms = {p.name for p in LIBRARY.iterdir() if (p / "__init__.py").is_file()}
    assert rooms == set(ROOMS) | ANYONE_MAY_CALL


@pytest.mark.parametrize("room", [*ROOMS, *ANYONE_MAY_CALL])
def test_a_room_imports_only_the_rooms_below_it(room):
    below = set(ROOMS[ROOMS.index(room) + 1:]) if room in ROOMS else set()
    allowed = below | ANYONE_MAY_CALL | {room} | {b for a, b in SAME_FLOOR if a == room}
    if room in ANYONE_MAY_CALL:
        allowed = {room}
    for path in sorted((LIBRARY / room).rglob("*.py")):
        for imported, line in _imports(path):
            assert imported in allowed, (
                f"{path.relative_to(LIBRARY.parent)}:{line} imports landmarks.{imported}, which is not below {room}")


@pytest.mark.parametrize("room", ["masks", "detect", "evaluate", "artifacts", "types", "viz", "data"])
def test_a_package_init_loads_no_module(room):
    """Importing one method (or one aligner) must not load the others: the heavy rooms' ``__init__`` import nothing
    of the project (``align``'s imports only its small ``base``; ``artifacts``' its errors and layout)."""
    allowed = {"artifacts": {"landmarks.artifacts.errors", "landmarks.artifacts.layout"}, "data": None}.get(room, set())
    tree = ast.parse((LIBRARY / room / "__init__.py").read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    if allowed is not None:
        assert {m for m in imported if m.startswith("landmarks")} <= allowed


def test_importing_a_mask_method_loads_no_other_method():
    import subprocess
    import sys

    code = ("import sys, landmarks.masks.optflow; "
            "print(sorted(m for m in sys.modules if m.startswith('landmarks.masks.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "landmarks.masks.autodidact" not in out and "landmarks.masks.temporal" not in out, out
