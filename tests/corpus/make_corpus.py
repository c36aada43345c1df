"""Regenerate the bad-input corpus (tests/corpus/): ``python tests/corpus/make_corpus.py``.

``base/`` is a valid dataset in the `folders` format (README.md): 3 traversals x 3 places, 128 x 64 PNGs.
Each ``cases/<name>/`` lists how it differs from ``base/`` and what the pipeline must say:

- files under ``files/`` replace or add files of ``base/`` (same relative path);
- ``delete.txt`` lists paths of ``base/`` to remove, one per line;
- ``expect.txt``: ``error <text>`` (the stage exits 2 with one line on stderr holding ``<file>`` and ``<text>``,
  ``<file>`` being the file named on the case's ``file`` line) or ``ok <table> <n>`` (a documented, handled case: the
  stage succeeds and its ``<table>.csv`` (records or pairs) has ``<n>`` rows).

The committed files are the corpus; this script only documents how they were made.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
W, H = 128, 64
SHIFTS = {"run0": 0, "run1": 5, "run2": -8}
TIMES = {"run0": 1_650_000_000, "run1": 1_650_007_200, "run2": 1_650_014_400}


def scene(place: int, dx: int) -> np.ndarray:
    rng = np.random.default_rng(place)
    img = rng.integers(0, 255, (H // 4, W // 4, 3), dtype=np.uint8)
    return np.roll(cv2.resize(img, (W, H), interpolation=cv2.INTER_CUBIC), dx, axis=1)


def png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", img)
    assert ok
    return buf.tobytes()


def write(path: Path, data: bytes | str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data.encode() if isinstance(data, str) else data)


def times_csv(rows: dict) -> str:
    return "traversal,time\n" + "".join(f"{t},{v}\n" for t, v in rows.items())


def gt_csv(rows: list[tuple[str, int, float | str]]) -> str:
    return "traversal,place,shift_px\n" + "".join(f"{t},{p},{s}\n" for t, p, s in rows)


GT = [(t, p, s) for t, s in SHIFTS.items() for p in range(3)]

# name -> (replaced files, deleted files, expectation, the file the message must name)
CASES = {
    "zero_byte_image": ({"run1/0.png": b""}, [], "error empty image file", "run1/0.png"),
    "truncated_image": ({"run1/0.png": png(scene(0, 5))[:150]}, [], "error unreadable or truncated", "run1/0.png"),
    "wrong_size": ({"run2/1.png": png(cv2.resize(scene(1, -8), (96, 64)))}, [], "error image is 96x64", "run2/1.png"),
    "grayscale": ({"run1/2.png": png(cv2.cvtColor(scene(2, 5), cv2.COLOR_BGR2GRAY))}, [], "ok records 9", ""),
    "non_numeric_ground_truth": ({"ground_truth.csv": gt_csv(GT[:4] + [("run1", 1, "abc")] + GT[5:])}, [],
                                 "error expected 'traversal,place,shift_px' with numbers", "ground_truth.csv:6"),
    "nan_shift": ({"ground_truth.csv": gt_csv(GT[:4] + [("run1", 1, "nan")] + GT[5:])}, [],
                  "error non-finite shift", "ground_truth.csv:6"),
    "missing_ground_truth_line": ({"ground_truth.csv": gt_csv(GT[:4] + GT[5:])}, [], "ok pairs 5", ""),
    "non_numeric_time": ({"times.csv": "traversal,time\nrun0,1650000000\nrun1,noon\nrun2,1650014400\n"}, [],
                         "error expected 'traversal,time' with a numeric time", "times.csv:3"),
    "duplicate_times": ({"times.csv": times_csv({**TIMES, "run2": TIMES["run1"]})}, [],
                        "error two traversals share the same time", "times.csv"),
    "unordered_times": ({"times.csv": times_csv(dict(reversed(list(TIMES.items()))))}, [], "ok pairs 6", ""),
    "empty_traversal": ({}, ["run2/0.png", "run2/1.png", "run2/2.png"], "error traversal folder holds no images", "run2"),
    "missing_traversal_folder": ({"times.csv": times_csv({**TIMES, "run3": 1_650_021_600})}, [],
                                 "error traversal folder listed in times.csv is missing", "run3"),
    "bad_place_name": ({"run1/left.png": png(scene(0, 5))}, [], "error", "run1/left.png"),
    "missing_times_file": ({}, ["times.csv"], "error times file is missing", "times.csv"),
}


def main() -> None:
    base = HERE / "base"
    shutil.rmtree(base, ignore_errors=True)
    for trav, dx in SHIFTS.items():
        for place in range(3):
            write(base / trav / f"{place}.png", png(scene(place, dx)))
    write(base / "times.csv", times_csv(TIMES))
    write(base / "ground_truth.csv", gt_csv(GT))
    cases = HERE / "cases"
    shutil.rmtree(cases, ignore_errors=True)
    for name, (files, deleted, expect, named) in CASES.items():
        for rel, data in files.items():
            write(cases / name / "files" / rel, data)
        if deleted:
            write(cases / name / "delete.txt", "".join(f"{d}\n" for d in deleted))
        write(cases / name / "expect.txt", f"{expect}\nfile {named}\n")


if __name__ == "__main__":
    main()
