"""Every message the project prints to a user, and the tests that make it: docs/messages.md.

A *message site* is a place in ``src/landmarks`` or ``stages`` that raises one of the one-line error classes
(``DataError`` and its subclasses ``ArtifactError`` and ``WeightsError``, ``StageError``, ``TrainingFailed``) or
warns (``warnings.warn``, a ``print`` of ``warning:``, a line added to a list of warnings). ``sites()`` finds them by
reading the sources (``ast``), each with its message as a template (``{...}`` where a value goes).

The tests say which of them they trigger when ``LANDMARKS_MESSAGE_LOG=<file>`` is set (``tests/conftest.py``
records each one-line error's construction and each ``warnings.warn`` with the test running it, in-process).
Regenerate the table after a full run of the suite::

    LANDMARKS_MESSAGE_LOG=/tmp/messages.jsonl python -m pytest -q -n 2 --dist loadgroup --randomly-seed=29
    python tests/messages.py /tmp/messages.jsonl

A site no in-process test constructs is matched instead by its text: a test file holding a literal piece of it (at
least ``MIN_QUOTE`` characters) asserts it, typically through the command line. ``tests/test_messages.py`` checks,
without running anything, that docs/messages.md has a row for every site.
"""

from __future__ import annotations

import ast
import json
import re
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

PROJECT = Path(__file__).resolve().parent.parent
SOURCES = (PROJECT / "src" / "landmarks", PROJECT / "stages")
TABLE = PROJECT / "docs" / "messages.md"
ERROR_CLASSES = {"DataError", "ArtifactError", "WeightsError", "StageError", "TrainingFailed"}
MIN_QUOTE = 16


@dataclass(frozen=True)
class Site:
    file: str  # relative to the project
    function: str
    kind: str  # error | warning
    template: str
    first_line: int
    last_line: int

    @property
    def key(self) -> str:
        return f"{self.file}::{self.function}::{self.template}"


def _template(node: ast.AST | None) -> str:
    """The message as written, ``{...}`` for each value put in."""
    if node is None:
        return ""
    if isinstance(node, ast.Constant):
        return str(node.value)
    if isinstance(node, ast.JoinedStr):
        return "".join(_template(v) if isinstance(v, ast.Constant) else "{...}" for v in node.values)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        return _template(node.left) + _template(node.right)
    if isinstance(node, ast.IfExp):
        return f"{_template(node.body)}|{_template(node.orelse)}"
    return "{...}"


def _call_name(call: ast.Call) -> str:
    f = call.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""


def _is_warning_call(call: ast.Call) -> bool:
    f = call.func
    if isinstance(f, ast.Attribute) and f.attr == "warn" and isinstance(f.value, ast.Name) and f.value.id == "warnings":
        return True
    if isinstance(f, ast.Attribute) and f.attr == "append" and "warning" in ast.unparse(f.value).lower():
        return True
    first = call.args[0] if call.args else None
    return _call_name(call) == "print" and _template(first).startswith("warning: ")


class _Finder(ast.NodeVisitor):
    def __init__(self, file: str):
        self.file, self.scope, self.found = file, [], []

    def _scoped(self, node):
        self.scope.append(node.name)
        self.generic_visit(node)
        self.scope.pop()

    visit_FunctionDef = visit_AsyncFunctionDef = visit_ClassDef = _scoped

    def _add(self, kind: str, call: ast.Call, node: ast.AST):
        message = call.args[0] if call.args else None
        self.found.append(Site(self.file, ".".join(self.scope) or "<module>", kind, _template(message),
                               node.lineno, node.end_lineno or node.lineno))

    def visit_Raise(self, node: ast.Raise):
        if isinstance(node.exc, ast.Call) and _call_name(node.exc) in ERROR_CLASSES:
            self._add("error", node.exc, node)
        self.generic_visit(node)

    def visit_Call(self, node: ast.Call):
        if _is_warning_call(node):
            self._add("warning", node, node)
        self.generic_visit(node)


def sites() -> list[Site]:
    """Every message site of the project, in file and line order."""
    out = []
    for root in SOURCES:
        for path in sorted(root.rglob("*.py")):
            finder = _Finder(path.relative_to(PROJECT).as_posix())
            finder.visit(ast.parse(path.read_text(), str(path)))
            out += finder.found
    return out


def site_of(sites_by_file: dict[str, list[Site]], file: str, line: int) -> Site | None:
    for site in sites_by_file.get(file, ()):
        if site.first_line <= line <= site.last_line:
            return site
    return None


def _fits(site: Site, event: dict) -> bool:
    """Whether a recorded message (when the log has its text and function) is this site's."""
    if "message" not in event:
        return True
    if event.get("function") and event["function"].replace(".<locals>", "") != site.function:
        return False
    if not site.template.replace("{...}", "").strip():
        return True  # a message made elsewhere (``StageError(str(exc))``): its function says enough
    alternatives = [site.template, *site.template.split("|")]  # either branch of a conditional message
    return any(re.fullmatch(".*".join(re.escape(p) for p in t.split("{...}")), event["message"], re.S)
               for t in alternatives)


def _short_test(node_id: str) -> str:
    return re.sub(r"\[.*", "", node_id.split(" ")[0])


def _quotes(template: str) -> list[str]:
    """The literal pieces of a message long enough to identify it in a test's text."""
    return [p.strip() for p in template.split("{...}") if len(p.strip()) >= MIN_QUOTE]


def triggers(all_sites: list[Site], log: Path) -> dict[str, list[str]]:
    """{site key: tests}: the tests that constructed it (the log), else test files that quote it."""
    by_file = defaultdict(list)
    for site in all_sites:
        by_file[site.file].append(site)
    found: dict[str, set[str]] = defaultdict(set)
    for line in log.read_text().splitlines():
        event = json.loads(line)
        site = site_of(by_file, event["file"], event["line"])
        if site is None or not _fits(site, event):  # the source moved since the run: by function and text
            site = next((s for s in by_file.get(event["file"], ()) if _fits(s, event)), None)
        if site is not None and event["test"]:
            found[site.key].add(_short_test(event["test"]))
    texts = {p.relative_to(PROJECT).as_posix(): p.read_text() for p in sorted((PROJECT / "tests").rglob("*.py"))}
    texts |= {p.relative_to(PROJECT).as_posix(): p.read_text()  # the corpus's expected lines
              for p in sorted((PROJECT / "tests" / "corpus" / "cases").glob("*/expect.txt"))}
    for site in all_sites:
        if site.key not in found:
            quoted = {f"{name} (quotes it)" for name, text in texts.items() if name != "tests/messages.py"
                      and any(q in text for q in _quotes(site.template))}
            found[site.key] |= quoted
    return {k: sorted(v) for k, v in found.items()}


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("`", "'")


def render(all_sites: list[Site], found: dict[str, list[str]]) -> str:
    covered = sum(1 for s in all_sites if found.get(s.key))
    lines = ["# Every message, and the test that makes it", "",
             "Generated by `python tests/messages.py <log>` (see its docstring): every one-line error and warning the",
             "project prints, where it is raised, its text (`{...}`: a value put in; only the first line is printed),",
             "and the tests that trigger it. A test marked *(quotes it)* asserts the text, typically through the",
             "command line, where the recording does not reach. Do not edit by hand.", "",
             f"{len(all_sites)} messages ({sum(s.kind == 'error' for s in all_sites)} errors, "
             f"{sum(s.kind == 'warning' for s in all_sites)} warnings); {covered} triggered or asserted by a test, "
             f"{len(all_sites) - covered} not.", ""]
    current = None
    for site in all_sites:
        if site.file != current:
            current = site.file
            lines += ["", f"## `{site.file}`", "", "| where | kind | message | tests |", "|---|---|---|---|"]
        tests = found.get(site.key, [])
        shown = ", ".join(f"`{t}`" for t in tests[:3]) + (f" and {len(tests) - 3} more" if len(tests) > 3 else "")
        lines.append(f"| `{site.function}` | {site.kind} | {_cell(site.template)} | {shown or '**none**'} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> None:
    if len(argv) != 1:
        sys.exit("usage: python tests/messages.py <LANDMARKS_MESSAGE_LOG file of a full test run>")
    all_sites = sites()
    found = triggers(all_sites, Path(argv[0]))
    TABLE.write_text(render(all_sites, found))
    missing = [s for s in all_sites if not found.get(s.key)]
    print(f"{len(all_sites)} messages, {len(all_sites) - len(missing)} with a test; {TABLE} written")
    for s in missing:
        print(f"  no test: {s.file}:{s.first_line} {s.function}: {s.template[:100]}")


if __name__ == "__main__":
    main(sys.argv[1:])
