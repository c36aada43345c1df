"""The one reader of a recording's ``ground_truth.csv`` (``traversal,place,shift_px``), for every loader.

``shift_px`` is the horizontal shift of that image against the map traversal's image of the same place, in pixels
of the recorded images (their own width, before any resizing; rectify scales it to the evaluation width), with the
sign convention of ``../shared/data/README.md``. A loader says what a place is (:func:`read_shifts`'s
``place_key``: the folders loader's place number, the bag loader's multiple of the place spacing) and which images
exist; everything else, the parsing, the checks and the pairs, is here, so that every loader refuses the same bad
file with the same line.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from landmarks.data.records import DataError, Pair

HEADER = "traversal,place,shift_px"
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def read_shifts(gt_path: Path, place_key: Callable[[str], object], ids: Mapping) -> dict:
    """``(traversal, place key) -> shift_px`` of every row of ``gt_path``.

    ``place_key`` turns a row's ``place`` text into the loader's key (raising ``ValueError`` on text that is no
    number, ``DataError`` with its own reason on a number that is no place); ``ids`` maps ``(traversal, key)`` to
    an image id. Refused in one line naming the file and line: an empty file, a header that lacks a column (line 1:
    a ';'-separated export, a file without its header line), no data rows, a value that is not a number or not
    finite, more values than the header names (a decimal comma), a row naming no image, the same image listed
    twice (even with the same shift), a file that is not UTF-8 text. A byte-order mark (a spreadsheet's export) is
    read as such, not as part of the header."""
    try:
        lines = Path(gt_path).read_text(encoding="utf-8-sig").splitlines()
    except UnicodeDecodeError:
        raise DataError(f"{gt_path}: not a text file (expected columns {HEADER})") from None
    reader = csv.DictReader(lines)
    if not reader.fieldnames:
        raise DataError(f"{gt_path}: empty file (expected header {HEADER!r}, then one row per image)")
    reader.fieldnames = [f.strip() for f in reader.fieldnames]  # "traversal, place, shift_px" is the header too
    _check_header(gt_path, reader.fieldnames)
    shifts, line_of = {}, {}
    for lineno, row in enumerate(reader, start=2):
        if None in row:  # a decimal comma: "run1,1,5,5" would silently read shift 5
            raise DataError(f"{gt_path}:{lineno}: more values than the header {HEADER!r} names")
        try:
            key = (row["traversal"].strip(), place_key(row["place"].strip()))
            shift = float(row["shift_px"])
        except DataError as exc:  # the loader's own reason, e.g. a place between two place spacings
            raise DataError(f"{gt_path}:{lineno}: {exc}") from None
        except (KeyError, AttributeError, ValueError, TypeError):
            raise DataError(f"{gt_path}:{lineno}: expected {HEADER!r} with numbers") from None
        if not np.isfinite(shift):
            raise DataError(f"{gt_path}:{lineno}: non-finite shift {row['shift_px'].strip()!r}")
        if key not in ids:
            raise DataError(f"{gt_path}:{lineno}: no image for traversal {key[0]!r} at place {row['place'].strip()}")
        if key in shifts:
            raise DataError(f"{gt_path}:{lineno}: traversal {key[0]!r} at place {row['place'].strip()} listed "
                            f"twice (first on line {line_of[key]})")
        shifts[key], line_of[key] = shift, lineno
    if not shifts:
        raise DataError(f"{gt_path}: no data rows (expected header {HEADER!r}, then one row per image)")
    return shifts


def _check_header(gt_path: Path, fields: list[str]) -> None:
    """The header names the three columns (more are allowed); else one line naming it and, where it is one, the
    cause: another separator (a ';' export) or no header at all (the first row is data)."""
    if set(HEADER.split(",")) <= set(fields):
        return
    header = ",".join(fields)
    hint = ""
    if set(HEADER.split(",")) <= {f.strip() for f in re.split(r"[;\t|]", header)}:
        hint = " (comma-separated)"
    elif any(_NUMBER.fullmatch(f) for f in fields):
        hint = " (the first line is a data row: the header line is missing)"
    raise DataError(f"{gt_path}:1: header {header!r}, expected {HEADER!r}{hint}")


def pairs_of(gt_path: Path, shifts: Mapping, ids: Mapping, order: Sequence[str], map_traversal: str) -> list[Pair]:
    """Each listed image of a non-map traversal paired with the map traversal's image of its place, ``gt =
    shift(query) - shift(map)`` (0 where the map's image is not listed), in traversal then place order. Ground
    truth that pairs nothing is refused in one line: never a silent "mean error nan"."""
    pairs = []
    for (trav, place), shift in sorted(shifts.items(), key=lambda kv: (order.index(kv[0][0]), kv[0][1])):
        if trav == map_traversal or (map_traversal, place) not in ids:
            continue
        pairs.append(Pair(len(pairs), ids[(map_traversal, place)], ids[(trav, place)],
                          shift - shifts.get((map_traversal, place), 0.0)))
    if not pairs and len(order) < 2:
        raise DataError(f"{gt_path}: no evaluation pair: only one traversal ({', '.join(order)}) is recorded, and a "
                        "pair needs the map traversal and a repeat of it")
    if not pairs:
        raise DataError(f"{gt_path}: no evaluation pair (ground truth was given, but no listed image of a traversal "
                        f"other than the map {map_traversal!r} has a map image at its place)")
    return pairs
