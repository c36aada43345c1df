"""docs/messages.md lists every message the project prints (tests/messages.py finds them in the sources), each with
the tests that make it; a new message without its row, or a row of a message that is gone, fails here."""

from __future__ import annotations

import re

from messages import TABLE, Site, _cell, render, sites


def table_rows() -> set[tuple[str, str, str, str]]:
    """(file, function, kind, message cell) of each row of docs/messages.md."""
    rows, file = set(), None
    for line in TABLE.read_text().splitlines():
        heading = re.fullmatch(r"## `(.+)`", line)
        if heading:
            file = heading.group(1)
        row = re.fullmatch(r"\| `(.+?)` \| (error|warning) \| (.*) \| (.*) \|", line)
        if row and file:
            rows.add((file, row.group(1), row.group(2), row.group(3)))
    return rows


def test_every_message_has_its_row_and_every_row_a_message():
    want = {(s.file, s.function, s.kind, _cell(s.template)) for s in sites()}
    have = table_rows()
    assert not want - have, f"messages without a row in {TABLE.name} (regenerate it, see tests/messages.py): " \
                            f"{sorted(want - have)[:5]}"
    assert not have - want, f"rows of messages that are gone: {sorted(have - want)[:5]}"


def test_the_finder_sees_errors_warnings_and_their_templates(tmp_path):
    """A planted source: an f-string error, a warning, a concatenated message, in their functions."""
    import ast

    from messages import _Finder

    source = ('def f(path):\n    raise DataError(f"{path}: empty" + " file")\n'
              'class C:\n    def g(self):\n        warnings.warn("odd")\n        raise ValueError("not ours")\n')
    finder = _Finder("x.py")
    finder.visit(ast.parse(source))
    assert finder.found == [Site("x.py", "f", "error", "{...}: empty file", 2, 2),
                            Site("x.py", "C.g", "warning", "odd", 5, 5)]
    assert "| `f` | error | {...}: empty file | **none** |" in render(finder.found, {})
