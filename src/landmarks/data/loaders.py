"""Loaders for the published teach-and-repeat formats and for a user's own recordings.

Each loader reads a folder and returns a :class:`~landmarks.data.records.Dataset` whose images are read lazily.
Ground-truth shifts follow the project's sign, ``gt = x(query) - x(map)``, in pixels at the source width.
Sources that store only a visit order get times by the documented rule ``time = start_time + index * interval_s``.

- :func:`load_visits_table`: places x visits with a table of per-visit shifts (the GRIEF "planetarium" format).
- :func:`load_seasons`: one folder per season with ``displacements.txt`` (the GRIEF "stromovka" format).
- :func:`load_folders`: one folder per traversal, images named by place, a times file (a user's own robot).
"""

from __future__ import annotations

import csv
import re
from itertools import combinations
from pathlib import Path

import numpy as np

from landmarks.data.ground_truth import pairs_of, read_shifts
from landmarks.data.imageio import read_rgb
from landmarks.data.records import DataError, Dataset, ImageRecord, Pair, dataset_name_of, existing_root

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".ppm", ".tif", ".tiff")


def _file_reader(paths: dict[str, Path], size: tuple[int, int] | None):
    """A read_image function over ``paths`` that checks every image has the dataset's size (width, height)."""

    def read(image_id: str) -> np.ndarray:
        img = read_rgb(paths[image_id])
        if size is not None and (img.shape[1], img.shape[0]) != size:
            raise DataError(
                f"{paths[image_id]}: image is {img.shape[1]}x{img.shape[0]}, the dataset's images are {size[0]}x{size[1]}"
            )
        return img

    return read


def _probe_size(path: Path) -> tuple[int, int]:
    img = read_rgb(path)
    return img.shape[1], img.shape[0]


def _read_number_rows(path: Path, expected_cols: int | None = None) -> list[list[float]]:
    """Whitespace/tab/comma separated numbers, one row a line; blank lines skipped; errors name file and line."""
    if not path.is_file():
        raise DataError(f"{path}: ground-truth file is missing")
    rows = []
    for lineno, line in enumerate(path.read_text().splitlines(), start=1):
        fields = [f for f in re.split(r"[\s,;]+", line.strip()) if f]
        if not fields:
            continue
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise DataError(f"{path}:{lineno}: non-numeric ground truth {line.strip()!r}") from None
        if not all(np.isfinite(values)):
            raise DataError(f"{path}:{lineno}: non-finite ground truth {line.strip()!r}")
        if expected_cols is not None and len(values) < expected_cols:
            raise DataError(f"{path}:{lineno}: expected {expected_cols} values, found {len(values)}")
        rows.append(values)
    return rows


def load_visits_table(
    root: str | Path,
    name: str = "planetarium",
    image_pattern: str = "images/{visit:02d}{place:02d}.png",
    shifts_file: str = "ground_truth/angles.txt",
    start_time: float = 1252368000.0,
    interval_s: float = 30 * 86400.0,
) -> Dataset:
    """Places x visits with one row of per-visit shifts per place.

    ``shifts_file`` holds one row per place (1-based places in file order) and one column per visit (1-based):
    the horizontal shift of that visit's image relative to visit 1 of the place. Every pair of visits i < j of a
    place is an evaluation pair with map = visit i, query = visit j and ``gt = shift[j] - shift[i]``.
    Visit v gets ``time = start_time + (v - 1) * interval_s`` (the source stores only the order).
    """
    root = existing_root(root)
    table = _read_number_rows(root / shifts_file)
    if not table:
        raise DataError(f"{root / shifts_file}: no ground-truth rows")
    n_visits = len(table[0])
    for i, row in enumerate(table, start=1):
        if len(row) != n_visits:
            raise DataError(f"{root / shifts_file}:{i}: {len(row)} visits, the first row has {n_visits}")
    records, paths, pairs = [], {}, []
    for place, row in enumerate(table):
        ids = []
        for visit in range(n_visits):
            path = root / image_pattern.format(visit=visit + 1, place=place + 1)
            if not path.is_file():
                raise DataError(f"{path}: image of place {place + 1}, visit {visit + 1} is missing")
            image_id = f"p{place:03d}_t{visit:03d}"
            records.append(ImageRecord(image_id, place, visit, start_time + visit * interval_s))
            paths[image_id] = path
            ids.append(image_id)
        for i, j in combinations(range(n_visits), 2):
            pairs.append(Pair(len(pairs), ids[i], ids[j], row[j] - row[i]))
    size = _probe_size(next(iter(paths.values())))
    return Dataset(name, tuple(records), tuple(pairs), size[0], size[1], _file_reader(paths, size),
                   meta={"source": str(root), "format": "visits_table"})


def load_seasons(
    root: str | Path,
    name: str = "stromovka",
    season_glob: str = "season_*",
    displacements_file: str = "displacements.txt",
    reference_season: int = 0,
    start_time: float = 1404172800.0,
    interval_s: float = 182 * 86400.0,
) -> Dataset:
    """One folder per season (traversal) with images in path order and ``displacements.txt`` ("dx dy" per image,
    the shift of that image relative to the same place in the reference season).

    Pairs: for each other season s and place i, map = reference image i, query = season s image i,
    ``gt = dx_s[i] - dx_ref[i]``. Season k gets ``time = start_time + k * interval_s``.
    """
    root = existing_root(root)
    seasons = sorted(p for p in root.glob(season_glob) if p.is_dir())
    if len(seasons) < 2:
        raise DataError(f"{root}: expected at least two season folders matching {season_glob!r}, found {len(seasons)}")
    if isinstance(reference_season, bool) or not isinstance(reference_season, int) \
            or not 0 <= reference_season < len(seasons):
        raise DataError(f"dataset.loader.reference_season={reference_season!r}: expected the index of one of the "
                        f"{len(seasons)} season folders of {root} (0-{len(seasons) - 1})")
    records, paths, dx = [], {}, []
    n_places = None
    for k, folder in enumerate(seasons):
        images = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not images:
            raise DataError(f"{folder}: season folder holds no images")
        rows = _read_number_rows(folder / displacements_file, expected_cols=1)
        if len(rows) != len(images):
            raise DataError(f"{folder / displacements_file}: {len(rows)} lines for {len(images)} images")
        if n_places is None:
            n_places = len(images)
        elif len(images) != n_places:
            raise DataError(f"{folder}: {len(images)} images, {seasons[0]} has {n_places}")
        dx.append([r[0] for r in rows])
        for place, path in enumerate(images):
            image_id = f"p{place:03d}_t{k:03d}"
            records.append(ImageRecord(image_id, place, k, start_time + k * interval_s))
            paths[image_id] = path
    pairs = []
    for k in range(len(seasons)):
        if k == reference_season:
            continue
        for place in range(n_places):
            pairs.append(Pair(len(pairs), f"p{place:03d}_t{reference_season:03d}", f"p{place:03d}_t{k:03d}",
                              dx[k][place] - dx[reference_season][place]))
    size = _probe_size(paths[records[0].image_id])
    return Dataset(name, tuple(records), tuple(pairs), size[0], size[1], _file_reader(paths, size),
                   meta={"source": str(root), "format": "seasons"})


_PLACE_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def _place_key(stem: str) -> float:
    if not _PLACE_NUMBER.fullmatch(stem):  # float() alone would take "1_0" (10), " 1" and "nan"
        raise DataError(f"image name {stem!r} is not a place number (e.g. distance along the path)")
    key = float(stem)
    if not np.isfinite(key):
        raise DataError(f"image name {stem!r} is not a finite place number (e.g. distance along the path)")
    return key


def load_folders(
    root: str | Path,
    name: str | None = None,
    times_file: str = "times.csv",
    ground_truth_file: str = "ground_truth.csv",
    map_traversal: str | None = None,
) -> Dataset:
    """A user's own recordings (layout documented in README.md)::

        root/times.csv          traversal,time[,condition]   (folder name, UNIX seconds, optional label)
        root/<traversal>/<place>.png                    place = a number, e.g. metres along the path
        root/ground_truth.csv   traversal,place,shift_px   (optional) shift relative to the map traversal

    Places are matched across traversals by their number. Traversals are ordered by time; duplicate times are an
    error. Without ground truth the dataset has no evaluation pairs (masks and training still work). With it, each
    listed image of a non-map traversal is paired with the map traversal's image of the same place, with
    ``gt = shift(query) - shift(map)`` (the map's own shift is 0 when it is not listed).
    """
    root = existing_root(root)
    times_path = root / times_file
    if not times_path.is_file():
        raise DataError(f"{times_path}: times file is missing (columns: traversal,time)")
    times, labels = _read_times(times_path)
    order = sorted(times, key=times.get)
    if map_traversal is not None and map_traversal not in order:
        raise DataError(f"dataset.loader.map_traversal={map_traversal!r}: not a traversal of {times_path} (it lists "
                        f"{', '.join(order[:10])}{', ...' if len(order) > 10 else ''})")
    warnings: list[str] = []
    place_keys: set[float] = set()
    per_trav: dict[str, dict[float, Path]] = {}
    for trav in order:
        folder = root / trav
        if not folder.is_dir():
            raise DataError(f"{folder}: traversal folder listed in {times_file} is missing")
        images = _traversal_images(folder, warnings)
        if not images:
            raise DataError(f"{folder}: traversal folder holds no images")
        per_trav[trav] = images
        place_keys |= set(images)
    warnings += _unlisted_folders(root, set(order), times_file)
    places = sorted(place_keys)
    place_index = {k: i for i, k in enumerate(places)}
    records, paths, ids = [], {}, {}
    for t_idx, trav in enumerate(order):
        for key, path in sorted(per_trav[trav].items()):
            image_id = f"p{place_index[key]:03d}_t{t_idx:03d}"
            records.append(ImageRecord(image_id, place_index[key], t_idx, times[trav]))
            paths[image_id] = path
            ids[(trav, key)] = image_id
    pairs = _folder_pairs(root / ground_truth_file, ids, order, map_traversal or order[0])
    size = _probe_size(paths[records[0].image_id])
    return Dataset(name or dataset_name_of(root), tuple(records), tuple(pairs), size[0], size[1],
                   _file_reader(paths, size),
                   meta={"source": str(root), "format": "folders", "places": places, "traversals": order,
                         "warnings": warnings, "ground_truth_file": ground_truth_file,
                         "conditions": {r.image_id: labels[order[r.traversal]] for r in records} if labels else None})


def _read_times(times_path: Path) -> tuple[dict[str, float], dict[str, str]]:
    """``traversal,time`` rows: every time finite, every traversal once, no two at the same time, at least one row;
    and the optional ``condition`` column (the traversal's condition, e.g. day, night): filled for all or none."""
    try:
        text = times_path.read_text(encoding="utf-8-sig")  # a spreadsheet's byte-order mark is no header
    except UnicodeDecodeError:
        raise DataError(f"{times_path}: not a text file (expected columns traversal,time)") from None
    reader = csv.DictReader(text.splitlines())
    if not reader.fieldnames:
        raise DataError(f"{times_path}: empty times file (expected a header 'traversal,time' and one row a traversal)")
    fields = [f.strip() for f in reader.fieldnames if f is not None]
    if "traversal" not in fields or "time" not in fields:
        header = ",".join(fields)
        hint = " (comma-separated)" if any(sep in header for sep in ";\t") else ""
        raise DataError(f"{times_path}:1: header {header!r}, expected 'traversal,time'{hint}")
    reader.fieldnames = fields
    times: dict[str, float] = {}
    labels: dict[str, str] = {}
    line_of: dict[str, int] = {}
    at_time: dict[float, str] = {}
    for lineno, row in enumerate(reader, start=2):
        if None in row:  # e.g. a decimal comma: "run1,1,5" would silently read time 1
            raise DataError(f"{times_path}:{lineno}: more values than the header 'traversal,time' names")
        try:
            trav, t = row["traversal"].strip(), float(row["time"])
        except (KeyError, AttributeError, ValueError, TypeError):
            raise DataError(f"{times_path}:{lineno}: expected 'traversal,time' with a numeric time") from None
        if not np.isfinite(t):
            raise DataError(f"{times_path}:{lineno}: non-finite time {row['time'].strip()!r} for traversal {trav!r}")
        if not trav or trav.startswith(".") or "/" in trav or "\\" in trav:
            raise DataError(f"{times_path}:{lineno}: {trav!r} is not a traversal folder name")
        if trav in times:
            raise DataError(f"{times_path}:{lineno}: traversal {trav!r} listed twice (first on line {line_of[trav]})")
        if t in at_time:
            raise DataError(f"{times_path}:{lineno}: two traversals share the same time {row['time'].strip()}: "
                            f"{trav!r} and {at_time[t]!r} (line {line_of[at_time[t]]})")
        times[trav], line_of[trav], at_time[t] = t, lineno, trav
        if (row.get("condition") or "").strip():
            labels[trav] = row["condition"].strip()
    if labels and len(labels) != len(times):
        blank = next(t for t in times if t not in labels)
        raise DataError(f"{times_path}:{line_of[blank]}: the condition column is filled for some traversals only: "
                        f"{blank!r} has none (fill it for every traversal, or for none)")
    if not times:
        raise DataError(f"{times_path}: no traversals listed (header only; one row a traversal: traversal,time)")
    return times, labels


def _traversal_images(folder: Path, warnings: list[str]) -> dict[float, Path]:
    """A traversal's images keyed by place number. Two files for one place (``01.png`` and ``1.png``, ``0.png`` and
    ``0.jpg``) are an error naming both; files that are not images are left out with a warning naming them (hidden
    files, e.g. ``.DS_Store``, silently)."""
    images: dict[float, Path] = {}
    skipped = []
    for path in sorted(folder.iterdir()):
        if path.name.startswith("."):
            continue
        if path.is_dir() or path.suffix.lower() not in IMAGE_SUFFIXES:
            skipped.append(path.name)
            continue
        key = _place_key_in(path)
        if key in images:
            raise DataError(f"{path}: same place {key:g} as {images[key].name}; keep one file per place")
        images[key] = path
    if skipped:
        warnings.append(f"{folder}: left out {len(skipped)} entries that are not images "
                        f"({', '.join(skipped[:5])}{', ...' if len(skipped) > 5 else ''}; images: {', '.join(IMAGE_SUFFIXES)})")
    return images


def _unlisted_folders(root: Path, listed: set[str], times_file: str) -> list[str]:
    """Folders beside the traversals that hold images but are not in the times file: left out, with a warning."""
    out = []
    for path in sorted(root.iterdir()):
        if path.is_dir() and not path.name.startswith(".") and path.name not in listed:
            if any(p.suffix.lower() in IMAGE_SUFFIXES for p in path.iterdir()):
                out.append(f"{path}: folder of images not listed in {times_file}: left out (list it to use it)")
    return out


def _place_key_in(path: Path) -> float:
    try:
        return _place_key(path.stem)
    except DataError as exc:
        raise DataError(f"{path}: {exc}") from None


def _folder_pairs(gt_path: Path, ids: dict, order: list[str], map_trav: str) -> list[Pair]:
    if not gt_path.is_file():
        return []
    return pairs_of(gt_path, read_shifts(gt_path, _ground_truth_place, ids), ids, order, map_trav)


def _ground_truth_place(text: str) -> float:
    try:
        return _place_key(text)
    except DataError:  # its line speaks of image names: a ground-truth row's place is a number that is not one
        raise ValueError(text) from None
