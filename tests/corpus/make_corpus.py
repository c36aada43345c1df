"""Regenerate the bad-input corpus (tests/corpus/): ``python tests/corpus/make_corpus.py``.

``base/`` is a valid dataset in the `folders` format (README.md): 3 traversals x 3 places, 128 x 64 PNGs.
Each ``cases/<name>/`` lists how it differs from ``base/`` and what the pipeline must say:

- files under ``files/`` replace or add files of ``base/`` (same relative path);
- ``copy.txt``: ``<from>\t<to>`` lines, a file of ``base/`` copied to another path (no binary duplicates committed);
- ``truncate.txt``: ``<path>\t<bytes>`` lines, a file of ``base/`` cut to its first ``<bytes>`` bytes;
- ``delete.txt`` lists paths of ``base/`` to remove, one per line;
- ``expect.txt``, line 1: ``error <text>`` (the stage exits 2 with one line on stderr holding ``<file>`` and
  ``<text>``, ``<file>`` being the file named on line 2, ``file <file>``), ``ok <table> <n>`` (a documented, handled
  case: the stage succeeds and its ``<table>.csv`` (records or pairs) has ``<n>`` rows) or ``warn <table> <n> <text>``
  (handled, with a ``warning:`` line on stderr holding ``<file>`` and ``<text>``); optional line 3:
  ``overrides <key=value> ...``, configuration overrides of the run (a bad config value is a case too); optional
  ``env <NAME=value> ...``, environment variables of the run; optional ``column <table> <column> <v1,v2,...>``, the
  sorted distinct values that column of ``<table>.csv`` must hold (a handled case's documented result).

Every class of the README's table of handled inputs has cases here; tests/test_bad_inputs.py runs them all.
"""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
W, H = 128, 64
TRAVS = ("run0", "run1", "run2")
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


def tiff(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".tif", img)
    assert ok
    return buf.tobytes()


def jpeg(img: np.ndarray, orientation: int | None = None) -> bytes:
    """JPEG bytes, with an EXIF APP1 segment holding only the orientation tag (0x0112) when given."""
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert ok
    data = buf.tobytes()
    if orientation is None:
        return data
    tiff = (b"MM\x00\x2a" + struct.pack(">I", 8) + struct.pack(">H", 1)
            + struct.pack(">HHIHH", 0x0112, 3, 1, orientation, 0) + struct.pack(">I", 0))
    app1 = b"Exif\x00\x00" + tiff
    return data[:2] + b"\xff\xe1" + struct.pack(">H", len(app1) + 2) + app1 + data[2:]


def flat(w: int = W, h: int = H) -> np.ndarray:
    """A smooth image (a few hundred bytes as PNG) where the content does not matter, only the file's kind."""
    x = np.linspace(0, 255, w, dtype=np.float32)[None, :, None]
    y = np.linspace(0, 255, h, dtype=np.float32)[:, None, None]
    return np.concatenate([np.broadcast_to(x, (h, w, 1)), np.broadcast_to(y, (h, w, 1)),
                           np.full((h, w, 1), 128, np.float32)], axis=2).astype(np.uint8)


def write(path: Path, data: bytes | str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data.encode() if isinstance(data, str) else data)


def times_csv(rows: dict) -> str:
    return "traversal,time\n" + "".join(f"{t},{v}\n" for t, v in rows.items())


def gt_csv(rows: list[tuple[str, object, object]]) -> str:
    return "traversal,place,shift_px\n" + "".join(f"{t},{p},{s}\n" for t, p, s in rows)


GT = [(t, p, s) for t, s in SHIFTS.items() for p in range(3)]


def case(files=None, expect="", named="", copy=(), truncate=(), delete=(), overrides=(), env=(), column=""):
    return {"files": files or {}, "copy": list(copy), "truncate": list(truncate), "delete": list(delete),
            "expect": expect, "named": named, "overrides": list(overrides), "env": list(env), "column": column}


def cases() -> dict[str, dict]:
    c: dict[str, dict] = {}
    slots = [(t, p) for t in TRAVS for p in range(3)]

    # --- images: empty, truncated, not an image, wrong size; handled variants -----------------------------------
    for t, p in slots:
        c[f"zero_byte_image_{t}_{p}"] = case({f"{t}/{p}.png": b""}, "error empty image file", f"{t}/{p}.png")
        c[f"truncated_image_{t}_{p}"] = case(truncate=[(f"{t}/{p}.png", 150)], expect="error unreadable or truncated",
                                             named=f"{t}/{p}.png")
    for t in TRAVS:
        c[f"text_as_image_{t}"] = case({f"{t}/1.png": "not an image\n"}, "error unreadable or truncated", f"{t}/1.png")
    for i, (w, h) in enumerate([(96, 64), (128, 32), (256, 128)]):
        t = TRAVS[i]
        c[f"wrong_size_{w}x{h}"] = case({f"{t}/1.png": png(flat(w, h))},
                                        f"error image is {w}x{h}", f"{t}/1.png")
    c["wrong_size"] = c.pop("wrong_size_96x64")
    c["grayscale"] = case({"run1/2.png": png(cv2.cvtColor(flat(), cv2.COLOR_BGR2GRAY))}, "ok records 9")
    c["rgba_image"] = case({"run1/2.png": png(cv2.cvtColor(flat(), cv2.COLOR_BGR2BGRA))}, "ok records 9")
    c["sixteen_bit_image"] = case({"run1/2.png": png(flat().astype(np.uint16) * 257)}, "ok records 9")
    # Samples by their format's range (issue 33): one hot pixel in a 16-bit image changes nothing else; float and
    # signed samples are mapped by the documented rule, with a warning naming the file.
    hot = flat().astype(np.uint16) * 257
    hot[0, 0] = 65535
    c["sixteen_bit_hot_pixel"] = case({"run1/2.png": png(hot)}, "ok records 9")
    c["sixteen_bit_grayscale"] = case({"run1/2.png": png(cv2.cvtColor(flat(), cv2.COLOR_BGR2GRAY).astype(np.uint16)
                                                         * 257)}, "ok records 9")
    c["float_samples_tiff"] = case({"run1/2.tif": tiff(flat().astype(np.float32) / 255)},
                                   "warn records 9 float32 samples, read as intensities in [0, 1]", "run1/2.tif",
                                   delete=["run1/2.png"])
    c["signed_samples_tiff"] = case({"run1/2.tif": tiff(flat().astype(np.int16) * 128)},
                                    "warn records 9 signed int16 samples", "run1/2.tif", delete=["run1/2.png"])
    c["jpeg_image"] = case({"run1/2.jpg": jpeg(flat())}, "ok records 9", delete=["run1/2.png"])
    c["upper_case_suffix"] = case(copy=[("run1/2.png", "run1/2.PNG")], expect="ok records 9", delete=["run1/2.png"])
    # EXIF orientation applied: a JPEG stored upside down (orientation 3) or on its side (6: stored 64 x 128) is
    # read upright, so it has the dataset's size and content (tests/test_loaders.py checks the pixels).
    c["exif_rotated_180"] = case({"run1/2.jpg": jpeg(cv2.rotate(flat(), cv2.ROTATE_180), 3)}, "ok records 9",
                                 delete=["run1/2.png"])
    c["exif_rotated_90"] = case({"run1/2.jpg": jpeg(cv2.rotate(flat(), cv2.ROTATE_90_COUNTERCLOCKWISE), 6)},
                                "ok records 9", delete=["run1/2.png"])
    c["exif_rotated_wrong_size"] = case({"run1/2.jpg": jpeg(flat(), 6)}, "error image is 64x128", "run1/2.jpg",
                                        delete=["run1/2.png"])

    # --- place keys: two files for one place, names that are not (finite) place numbers ------------------------
    for t in TRAVS:
        c[f"place_collision_leading_zero_{t}"] = case(copy=[(f"{t}/1.png", f"{t}/01.png")], expect="error same place 1",
                                                      named=f"{t}/1.png")
        c[f"place_collision_suffix_{t}"] = case({f"{t}/0.jpg": jpeg(flat())}, "error same place 0",
                                                f"{t}/0.png")
        c[f"place_collision_decimal_{t}"] = case(copy=[(f"{t}/2.png", f"{t}/2.0.png")], expect="error same place 2",
                                                 named=f"{t}/2.png")
    for stem in ("1e0", "+1", "1.00", "001"):
        c[f"place_collision_{stem.replace('+', 'plus').replace('.', '_')}"] = case(
            copy=[("run1/1.png", f"run1/{stem}.png")], expect="error same place 1", named="run1/")
    for stem in ("left", "img_001", "1_0", "0x1", "nan", "inf", "-inf", "1 0", "one"):
        c[f"bad_place_name_{stem.replace(' ', '_').replace('-', 'minus')}"] = case(
            copy=[("run1/0.png", f"run1/{stem}.png")], expect="error is not a place number", named=f"run1/{stem}.png")
    c["bad_place_name"] = c.pop("bad_place_name_left")
    c["negative_place_ok"] = case(copy=[("run0/0.png", "run0/-1.png")], expect="ok records 10")
    c["fractional_places_ok"] = case(copy=[("run0/0.png", "run0/0.5.png"), ("run1/0.png", "run1/0.5.png")],
                                     expect="ok records 11")

    # --- files in a traversal that are not images; folders not listed ------------------------------------------
    for name, data in [("notes.txt", "a note\n"), ("Thumbs.db", b"\0" * 16), ("clip.gif", b"GIF89a"),
                       ("frame.webp", b"RIFF"), ("readme", "x\n"), ("0.png.bak", b"\0")]:
        c[f"not_an_image_{name.replace('.', '_')}"] = case({f"run1/{name}": data}, "warn records 9 not images",
                                                           f"run1: left out 1 entries that are not images ({name}")
    c["not_an_image_subfolder"] = case(copy=[("run2/0.png", "run2/raw/0.png")], expect="warn records 9 not images",
                                       named="run2")
    c["hidden_file_ignored"] = case({"run1/.DS_Store": b"\0\0\0\1Bud1"}, "ok records 9")
    c["unlisted_traversal_folder"] = case(copy=[("run0/0.png", "run3/0.png")], expect="warn records 9 not listed in times.csv",
                                          named="run3")
    c["unlisted_folder_hidden"] = case(copy=[("run0/0.png", ".cache/0.png")], expect="ok records 9")
    c["unlisted_folder_without_images"] = case({"docs/notes.txt": "x\n"}, "ok records 9")

    # --- the times file -----------------------------------------------------------------------------------------
    for i, t in enumerate(TRAVS):
        c[f"nan_time_{t}"] = case({"times.csv": times_csv({**TIMES, t: "nan"})}, "error non-finite time", f"times.csv:{i + 2}")
    for word in ("inf", "-inf", "1e999", "Infinity"):
        c[f"non_finite_time_{word.replace('-', 'minus')}"] = case({"times.csv": times_csv({**TIMES, "run1": word})},
                                                                  "error non-finite time", "times.csv:3")
    c["time_with_decimal_comma"] = case({"times.csv": times_csv({**TIMES, "run1": "1,5"})},
                                        "error more values than the header", "times.csv:3")
    for word, label in (("noon", "noon"), ("", "empty"), ("12:00", "clock")):
        c[f"non_numeric_time_{label}"] = case({"times.csv": times_csv({**TIMES, "run1": word})},
                                              "error expected 'traversal,time' with a numeric time", "times.csv:3")
    c["non_numeric_time"] = c.pop("non_numeric_time_noon")
    c["times_empty_file"] = case({"times.csv": ""}, "error empty times file", "times.csv")
    c["times_header_only"] = case({"times.csv": "traversal,time\n"}, "error no traversals listed", "times.csv")
    c["times_blank_lines_only"] = case({"times.csv": "\n\n\n"}, "error empty times file", "times.csv")
    c["times_wrong_header"] = case({"times.csv": "trav,t\nrun0,1\nrun1,2\nrun2,3\n"}, "error header", "times.csv:1")
    c["times_no_header"] = case({"times.csv": "run0,1650000000\nrun1,1650007200\nrun2,1650014400\n"}, "error header",
                                "times.csv:1")
    c["times_semicolons"] = case({"times.csv": "traversal;time\n" + "".join(f"{t};{v}\n" for t, v in TIMES.items())},
                                 "error expected 'traversal,time' (comma-separated)", "times.csv:1")
    c["times_binary"] = case({"times.csv": b"\xff\xfe\x00\x81garbage"}, "error not a text file", "times.csv")
    c["duplicate_times"] = case({"times.csv": times_csv({**TIMES, "run2": TIMES["run1"]})},
                                f"error two traversals share the same time {TIMES['run1']}: 'run2' and 'run1' (line 3)",
                                "times.csv:4")
    c["condition_column_partly_filled"] = case({"times.csv": "traversal,time,condition\n" + "".join(
        f"{t},{v},{lab}\n" for (t, v), lab in zip(TIMES.items(), ("day", "", "night")))},
        "error the condition column is filled for some traversals only: 'run1' has none", "times.csv:3")
    c["duplicate_traversal"] = case({"times.csv": times_csv(TIMES) + "run1,1650099999\n"}, "error listed twice",
                                    "times.csv:5")
    for label, name in (("parent", "../run0"), ("hidden", ".run0"), ("empty", ""), ("nested", "run0/sub")):
        c[f"bad_traversal_name_{label}"] = case({"times.csv": times_csv({**TIMES, name: 1_650_099_999})},
                                                "error is not a traversal folder name", "times.csv:5")
    c["unordered_times"] = case({"times.csv": times_csv(dict(reversed(list(TIMES.items()))))}, "ok pairs 6")
    c["times_spaces"] = case({"times.csv": "traversal , time\n" + "".join(f" {t} , {v} \n" for t, v in TIMES.items())},
                             "ok pairs 6")
    c["times_crlf"] = case({"times.csv": times_csv(TIMES).replace("\n", "\r\n")}, "ok pairs 6")
    c["times_byte_order_mark"] = case({"times.csv": "\ufeff" + times_csv(TIMES)}, "ok pairs 6")
    c["times_extra_column"] = case({"times.csv": "traversal,time,weather\n" + "".join(f"{t},{v},sun\n" for t, v in TIMES.items())},
                                   "ok pairs 6")
    c["missing_traversal_folder"] = case({"times.csv": times_csv({**TIMES, "run3": 1_650_021_600})},
                                         "error traversal folder listed in times.csv is missing", "run3")
    c["traversal_is_a_file"] = case({"times.csv": times_csv({**TIMES, "run3": 1_650_021_600}), "run3": "x\n"},
                                    "error traversal folder listed in times.csv is missing", "run3")
    c["missing_times_file"] = case(delete=["times.csv"], expect="error times file is missing", named="times.csv")
    c["empty_traversal"] = case(delete=["run2/0.png", "run2/1.png", "run2/2.png"],
                                expect="error traversal folder holds no images", named="run2")
    c["traversal_of_non_images_only"] = case({"run2/notes.txt": "x\n"}, "error traversal folder holds no images", "run2",
                                             delete=["run2/0.png", "run2/1.png", "run2/2.png"])

    # --- the ground-truth file ----------------------------------------------------------------------------------
    # A shift no wider view could hold (issue 33): refused, not scored.
    for label, shift in (("ground_truth_beyond_width", 1000), ("ground_truth_at_width", -W - 8)):
        c[label] = case({"ground_truth.csv": gt_csv(GT[:4] + [("run1", 1, shift)] + GT[5:])},
                        "error not less than the image width", "p001_t001")
    c["non_numeric_ground_truth"] = case({"ground_truth.csv": gt_csv(GT[:4] + [("run1", 1, "abc")] + GT[5:])},
                                         "error expected 'traversal,place,shift_px' with numbers", "ground_truth.csv:6")
    for word in ("nan", "inf", "-inf", "1e999"):
        label = "nan_shift" if word == "nan" else f"non_finite_shift_{word.replace('-', 'minus')}"
        c[label] = case({"ground_truth.csv": gt_csv(GT[:4] + [("run1", 1, word)] + GT[5:])}, "error non-finite shift",
                        "ground_truth.csv:6")
    c["empty_shift"] = case({"ground_truth.csv": gt_csv(GT[:4] + [("run1", 1, "")] + GT[5:])},
                            "error expected 'traversal,place,shift_px' with numbers", "ground_truth.csv:6")
    c["non_numeric_place_in_ground_truth"] = case({"ground_truth.csv": gt_csv(GT[:4] + [("run1", "one", 5)] + GT[5:])},
                                                  "error expected 'traversal,place,shift_px' with numbers",
                                                  "ground_truth.csv:6")
    c["duplicate_ground_truth_line"] = case({"ground_truth.csv": gt_csv(GT + [GT[4]])}, "error listed twice",
                                            "ground_truth.csv:11")
    c["duplicate_ground_truth_other_value"] = case({"ground_truth.csv": gt_csv(GT + [("run1", 1, 99)])},
                                                   "error listed twice (first on line 6)", "ground_truth.csv:11")
    c["duplicate_ground_truth_spelled_apart"] = case({"ground_truth.csv": gt_csv(GT + [("run1", "01", 5)])},
                                                     "error listed twice", "ground_truth.csv:11")
    c["duplicate_ground_truth_map_line"] = case({"ground_truth.csv": gt_csv(GT + [("run0", 2, 0)])}, "error listed twice",
                                                "ground_truth.csv:11")
    c["ground_truth_unknown_traversal"] = case({"ground_truth.csv": gt_csv(GT + [("run7", 1, 3)])},
                                               "error no image for traversal 'run7'", "ground_truth.csv:11")
    c["ground_truth_unknown_place"] = case({"ground_truth.csv": gt_csv(GT + [("run1", 9, 3)])},
                                           "error no image for traversal 'run1' at place 9", "ground_truth.csv:11")
    c["ground_truth_wrong_header"] = case({"ground_truth.csv": "trav,place,dx\n" + gt_csv(GT).split("\n", 1)[1]},
                                          "error header 'trav,place,dx', expected 'traversal,place,shift_px'",
                                          "ground_truth.csv:1")
    # the header's own problems on line 1, not a later "no evaluation pair" or "with numbers" on line 2
    c["ground_truth_no_header"] = case({"ground_truth.csv": gt_csv(GT).split("\n", 1)[1]},
                                       "error header 'run0,0,0', expected 'traversal,place,shift_px' (the first line "
                                       "is a data row: the header line is missing)", "ground_truth.csv:1")
    for label, sep in (("semicolons", ";"), ("tabs", "\t")):
        c[f"ground_truth_{label}"] = case({"ground_truth.csv": gt_csv(GT).replace(",", sep)},
                                          f"error header {sep.join(['traversal', 'place', 'shift_px'])!r}, expected "
                                          "'traversal,place,shift_px' (comma-separated)", "ground_truth.csv:1")
    c["ground_truth_missing_column"] = case({"ground_truth.csv": "traversal,place\n" + "".join(
        f"{t},{p}\n" for t, p, _ in GT)}, "error header 'traversal,place', expected 'traversal,place,shift_px'",
        "ground_truth.csv:1")
    # one ground-truth reader for every loader (issue 33): a decimal comma is refused; a spaced header is read as the
    # file means it
    c["ground_truth_decimal_comma"] = case({"ground_truth.csv": gt_csv(GT[:4]) + "run1,1,5,5\n" + gt_csv(GT[5:]).split(
        "\n", 1)[1]}, "error more values than the header", "ground_truth.csv:6")
    c["ground_truth_spaced_header"] = case({"ground_truth.csv": "traversal, place, shift_px\n" + gt_csv(GT).split(
        "\n", 1)[1]}, "ok pairs 6")
    c["ground_truth_binary"] = case({"ground_truth.csv": b"\xff\xfe\x00\x81"}, "error not a text file", "ground_truth.csv")
    c["ground_truth_header_only"] = case({"ground_truth.csv": "traversal,place,shift_px\n"},
                                         "error no data rows (expected header 'traversal,place,shift_px', then one row "
                                         "per image)", "ground_truth.csv")
    c["ground_truth_empty_file"] = case({"ground_truth.csv": ""}, "error empty file (expected header "
                                        "'traversal,place,shift_px', then one row per image)", "ground_truth.csv")
    c["ground_truth_map_only"] = case({"ground_truth.csv": gt_csv(GT[:3])}, "error no evaluation pair", "ground_truth.csv")
    # Ground truth given, but only for a traversal the split does not evaluate (TemporalCut holds out run2).
    c["ground_truth_not_evaluated"] = case({"ground_truth.csv": gt_csv(GT[:6])},
                                           "error the held-out traversals (run2) have no rows in ground_truth.csv; add "
                                           "them or lower dataset.split.n_eval_traversals", "base")
    c["missing_ground_truth_line"] = case({"ground_truth.csv": gt_csv(GT[:4] + GT[5:])}, "ok pairs 5")
    c["missing_map_ground_truth_line"] = case({"ground_truth.csv": gt_csv(GT[1:])}, "ok pairs 6")
    c["no_ground_truth_file"] = case(delete=["ground_truth.csv"], expect="ok pairs 0")
    c["ground_truth_byte_order_mark"] = case({"ground_truth.csv": "\ufeff" + gt_csv(GT)}, "ok pairs 6")
    c["ground_truth_crlf"] = case({"ground_truth.csv": gt_csv(GT).replace("\n", "\r\n")}, "ok pairs 6")
    c["ground_truth_place_spelled_apart"] = case({"ground_truth.csv": gt_csv([(t, f"0{p}", s) for t, p, s in GT])},
                                                 "ok pairs 6")
    c["map_traversal_given"] = case(expect="ok pairs 6", overrides=["dataset.loader.map_traversal=run1"])
    c["map_traversal_unknown"] = case(expect="error dataset.loader.map_traversal='run9': not a traversal of",
                                      named="times.csv (it lists run0, run1, run2)",
                                      overrides=["dataset.loader.map_traversal=run9"])
    c["map_traversal_unknown_without_ground_truth"] = case(
        expect="error dataset.loader.map_traversal='run9': not a traversal of",
        named="times.csv (it lists run0, run1, run2)", delete=["ground_truth.csv"],
        overrides=["dataset.loader.map_traversal=run9"])

    # --- configuration values, checked where they are read: one line naming the key ---------------------------
    for key, values in {"rectify.width": ["0", "-5", "abc", "1.5", "true", "null", "nan"],
                        "rectify.height": ["0", "abc", "-1"], "rectify.pyramid_levels": ["-1", "abc", "0.5"]}.items():
        for v in values:
            c[f"config_{key.split('.')[1]}_{v.replace('-', 'minus').replace('.', '_')}"] = case(
                expect="error expected an integer", named=f"{key}=", overrides=[f"{key}={v}"])
    k_ok = "[[100,0,64],[0,100,32],[0,0,1]]"
    calibrations = {
        "matrix_2x3": ("[[100,0,64],[0,100,32]]", "[0,0,0,0,0]", "camera_matrix"),
        "matrix_ragged": ("[[100,0,64],[0,100],[0,0,1]]", "[0,0,0,0,0]", "camera_matrix"),
        "matrix_text": ("[[a,0,64],[0,100,32],[0,0,1]]", "[0,0,0,0,0]", "camera_matrix"),
        "matrix_nan": ("[[nan,0,64],[0,100,32],[0,0,1]]", "[0,0,0,0,0]", "camera_matrix"),
        "matrix_zero_focal": ("[[0,0,64],[0,100,32],[0,0,1]]", "[0,0,0,0,0]", "camera_matrix"),
        "matrix_scalar": ("100", "[0,0,0,0,0]", "camera_matrix"),
        "distortion_three": (k_ok, "[0,0,0]", "distortion"),
        "distortion_text": (k_ok, "[a,b,c,d,e]", "distortion"),
        "distortion_inf": (k_ok, "[inf,0,0,0,0]", "distortion"),
    }
    for label, (k, d, named) in calibrations.items():
        c[f"calibration_{label}"] = case(expect="error dataset.calibration", named=named,
                                         overrides=[f"dataset.calibration={{camera_matrix:{k},distortion:{d}}}"])
    c["calibration_missing_distortion"] = case(expect="error dataset.calibration", named="distortion",
                                               overrides=[f"dataset.calibration={{camera_matrix:{k_ok}}}"])
    c["calibration_ok"] = case(expect="ok records 9",
                               overrides=[f"dataset.calibration={{camera_matrix:{k_ok},distortion:[0.01,0,0,0,0]}}"])
    c["split_holds_out_too_many"] = case(expect="error 3 traversal(s) (run0, run1, run2) cannot hold out "
                                         "dataset.split.n_eval_traversals=3 for evaluation: it needs more traversals",
                                         named="base", overrides=["dataset.split.n_eval_traversals=3"])
    c["split_holds_out_none"] = case(expect="error n_eval_traversals must be at least 1", named="dataset.split",
                                     overrides=["dataset.split.n_eval_traversals=0"])
    # a root that is no folder: named as configured, not as a later "times file is missing" (relative: from the
    # project root)
    for label, root, outcome in (("missing", "tests/corpus/no_such_recording", "folder does not exist"),
                                 ("a_file", "tests/corpus/make_corpus.py", "not a folder")):
        c[f"config_root_{label}"] = case(expect=f"error {root}: {outcome}", named="dataset.loader.root=/",
                                         overrides=[f"dataset.loader.root={root}"])
    c["times_file_renamed"] = case(expect="error times file is missing", named="when.csv",
                                   overrides=["dataset.loader.times_file=when.csv"])
    c["dataset_name_given"] = case(expect="ok records 9", overrides=["dataset.name=garden"])

    # --- stage-level values, checked when the config is composed (issue 33): one line naming key, value, example --
    stage_level = {"seed": ["-1", "abc", "1.5"], "n_jobs": ["0", "abc"],
                   "pipeline.seeds": ["[0,0]", "[]", "[0,-2]", "[a]"],
                   "train.threads": ["0"], "infer.threads": ["two"], "train.epochs": ["0"], "train.batch_size": ["0"],
                   "train.lr": ["-0.1", "nan"], "train.val_fraction": ["1.0"], "train.spike_factor": ["0.5"],
                   "train.spike_window": ["0"], "train.max_skipped_steps": ["-1"], "train.grad_clip_norm": ["-1"],
                   "train.lr_schedule": ["linear"], "train.early_stop_metric": ["loss"]}
    for key, values in stage_level.items():
        for v in values:
            label = v.translate(str.maketrans({"-": "minus", ".": "_", "[": "", "]": "", ",": "_"})) or "empty"
            c[f"config_{key.replace('.', '_')}_{label}"] = case(expect="error must be", named=f"{key}=",
                                                                overrides=[f"{key}={v}"])
    c["config_root_not_set"] = case(expect="error is not set: give it on the command line",
                                    named="dataset.loader.root", overrides=["dataset.loader.root=???"])

    # --- names that would leave the results folder (issue 33) ----------------------------------------------------
    for label, name in (("parent", "../x"), ("absolute", "/tmp/x"), ("nested", "a/b"), ("hidden", ".x"),
                        ("dot", "."), ("empty", "")):
        c[f"dataset_name_{label}"] = case(expect="error must be a plain folder name", named="dataset.name=",
                                          overrides=[f"dataset.name={name}"])
    c["layout_name_parent"] = case(expect="error must be a plain folder name", named="pipeline.layout.rectified=",
                                   overrides=["pipeline.layout.rectified=../x"])
    c["layout_name_absolute"] = case(expect="error must be a plain folder name", named="pipeline.layout.seeds=",
                                     overrides=["pipeline.layout.seeds=/tmp/x"])
    c["method_name_with_dash"] = case(expect="error must be a plain name without '-'", named="pipeline.methods[0]=",
                                      overrides=["pipeline.methods=[opt-flow]"])

    # --- the environment: a variable the project reads, unparseable (issue 33) -----------------------------------
    for label, value in (("abc", "abc"), ("minus5", "-5"), ("nan", "nan"), ("inf", "inf")):
        c[f"env_lock_wait_{label}"] = case(expect="error LANDMARKS_LOCK_WAIT_S", named="LANDMARKS_LOCK_WAIT_S",
                                           env=[f"LANDMARKS_LOCK_WAIT_S={value}"])

    # --- condition labels: one condition whatever the case and spacing (issue 33) ---------------------------------
    labelled = "traversal,time,condition\n" + "".join(f"{t},{v},{lab}\n" for (t, v), lab in zip(
        TIMES.items(), ("Night", " night ", "DAY")))
    c["condition_labels_differ_in_case"] = case({"times.csv": labelled}, "ok pairs 6",
                                                column="pairs condition night-day,night-night")
    c["condition_labels_with_inner_spaces"] = case({"times.csv": "traversal,time,condition\n" + "".join(
        f"{t},{v},{lab}\n" for (t, v), lab in zip(TIMES.items(), ("late  dusk", "Late dusk", "late dusk")))},
        "ok pairs 6", column="pairs condition late dusk-late dusk")

    # --- how many traversals: one cannot be evaluated, two can ------------------------------------------------------
    c["one_traversal"] = case({"times.csv": times_csv({"run0": TIMES["run0"]}), "ground_truth.csv": gt_csv(GT[:3])},
                              "error only one traversal (run0) is recorded",
                              "ground_truth.csv", delete=[f"{t}/{p}.png" for t in TRAVS[1:] for p in range(3)])
    c["two_traversals"] = case({"times.csv": times_csv({t: TIMES[t] for t in TRAVS[:2]}),
                                "ground_truth.csv": gt_csv(GT[:6])}, "ok pairs 3",
                               delete=[f"run2/{p}.png" for p in range(3)])
    return c


def main() -> None:
    base = HERE / "base"
    shutil.rmtree(base, ignore_errors=True)
    for trav, dx in SHIFTS.items():
        for place in range(3):
            write(base / trav / f"{place}.png", png(scene(place, dx)))
    write(base / "times.csv", times_csv(TIMES))
    write(base / "ground_truth.csv", gt_csv(GT))
    out = HERE / "cases"
    shutil.rmtree(out, ignore_errors=True)
    for name, spec in sorted(cases().items()):
        folder = out / name
        for rel, data in spec["files"].items():
            write(folder / "files" / rel, data)
        if spec["copy"]:
            write(folder / "copy.txt", "".join(f"{a}\t{b}\n" for a, b in spec["copy"]))
        if spec["truncate"]:
            write(folder / "truncate.txt", "".join(f"{a}\t{n}\n" for a, n in spec["truncate"]))
        if spec["delete"]:
            write(folder / "delete.txt", "".join(f"{d}\n" for d in spec["delete"]))
        text = f"{spec['expect']}\nfile {spec['named']}\n"
        if spec["overrides"]:
            text += "overrides " + " ".join(spec["overrides"]) + "\n"
        if spec["env"]:
            text += "env " + " ".join(spec["env"]) + "\n"
        if spec["column"]:
            text += "column " + spec["column"] + "\n"
        write(folder / "expect.txt", text)


if __name__ == "__main__":
    main()
