"""Loaders: the published formats, a user's folders, the sign convention, and clear errors on bad input."""

from __future__ import annotations

import csv
import re

import cv2
import numpy as np
import pytest

from landmarks.data.imageio import encode_png, read_rgb
from landmarks.data.loaders import load_folders, load_seasons, load_visits_table
from landmarks.data.records import DataError


def textured(width=320, height=120, seed=0):
    rng = np.random.default_rng(seed)
    img = rng.integers(0, 255, (height // 4, width // 4, 3), dtype=np.uint8)
    return cv2.resize(img, (width, height), interpolation=cv2.INTER_CUBIC)


def shifted(img, dx):
    """A view of the same scene whose content moved right by dx: a point at u appears at u + dx."""
    return np.roll(img, dx, axis=1)


def write(path, img):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(encode_png(img))


def phase_shift(map_img, query_img):
    """Independent estimate of x(query) - x(map) by phase correlation."""
    a = cv2.cvtColor(map_img, cv2.COLOR_RGB2GRAY).astype(np.float64)
    b = cv2.cvtColor(query_img, cv2.COLOR_RGB2GRAY).astype(np.float64)
    (dx, _), _ = cv2.phaseCorrelate(a, b)
    return dx


def make_folders(root, shifts=(0, 7, -12)):
    """Three traversals of three places; traversal k is the scene moved by shifts[k]."""
    rows = []
    for k, dx in enumerate(shifts):
        for place in (0.0, 1.0, 2.0):
            write(root / f"run{k}" / f"{place:g}.png", shifted(textured(seed=int(place)), dx))
            rows.append({"traversal": f"run{k}", "place": f"{place:g}", "shift_px": dx})
    (root / "times.csv").write_text("traversal,time\n" + "".join(f"run{k},{1000 + 3600 * k}\n" for k in range(len(shifts))))
    with (root / "ground_truth.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, ["traversal", "place", "shift_px"])
        w.writeheader()
        w.writerows(rows)


def test_folders_loader_records_pairs_and_sign(tmp_path):
    make_folders(tmp_path)
    ds = load_folders(tmp_path)
    assert len(ds.records) == 9 and ds.width == 320 and ds.height == 120
    assert [r.time for r in ds.records if r.place == 0] == [1000, 4600, 8200]
    assert len(ds.pairs) == 6
    for pair in ds.pairs:
        est = phase_shift(ds.read_image(pair.map_id), ds.read_image(pair.query_id))
        assert est == pytest.approx(pair.gt_px, abs=0.5)
    assert sorted({p.gt_px for p in ds.pairs}) == [-12, 7]


def test_folders_loader_without_ground_truth_has_no_pairs(tmp_path):
    make_folders(tmp_path)
    (tmp_path / "ground_truth.csv").unlink()
    assert load_folders(tmp_path).pairs == ()


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda r: (r / "times.csv").write_text("traversal,time\nrun0,1\nrun1,x\nrun2,3\n"), "times.csv:3"),
        (lambda r: (r / "times.csv").write_text("traversal,time\nrun0,1\nrun1,1\nrun2,3\n"),
         r"times.csv:3: two traversals share the same time 1: 'run1' and 'run0' \(line 2\)$"),
        (lambda r: (r / "times.csv").write_text("traversal,time,condition\nrun0,1,day\nrun1,2,\nrun2,3\n"),
         r"times.csv:3: the condition column is filled for some traversals only: 'run1' has none"),
        (lambda r: (r / "ground_truth.csv").write_text("traversal;place;shift_px\nrun1;0;7\n"),
         r"ground_truth.csv:1: header 'traversal;place;shift_px', expected 'traversal,place,shift_px' "
         r"\(comma-separated\)$"),
        (lambda r: (r / "ground_truth.csv").write_text("run0,0,0\nrun1,0,7\n"),
         r"ground_truth.csv:1: header 'run0,0,0', expected 'traversal,place,shift_px' \(the first line is a data row"),
        (lambda r: (r / "ground_truth.csv").write_text("traversal,place,shift_px\n"),
         r"ground_truth.csv: no data rows \(expected header 'traversal,place,shift_px', then one row per image\)$"),
        (lambda r: (r / "ground_truth.csv").write_text(""), r"ground_truth.csv: empty file \(expected header"),
        (lambda r: (r / "ground_truth.csv").write_text("traversal,place,shift_px\nrun1,0,abc\n"), "ground_truth.csv:2"),
        (lambda r: (r / "ground_truth.csv").write_text("traversal,place,shift_px\nrun1,0,nan\n"), "non-finite"),
        (lambda r: [p.unlink() for p in (r / "run2").iterdir()], "holds no images"),
        (lambda r: (r / "run1" / "0.png").write_bytes(b""), "0.png: empty image file"),
        (lambda r: (r / "run1" / "0.png").write_bytes((r / "run1" / "1.png").read_bytes()[:200]), "0.png: unreadable or truncated"),
        (lambda r: write(r / "run1" / "0.png", textured(160, 60)), "0.png: image is 160x60"),
    ],
)
def test_folders_bad_input_names_the_file(tmp_path, mutate, message):
    make_folders(tmp_path)
    mutate(tmp_path)
    with pytest.raises(DataError, match=message) as err:
        ds = load_folders(tmp_path)
        for r in ds.records:
            ds.read_image(r.image_id)
    assert "\n" not in str(err.value)


def test_grayscale_is_replicated_to_rgb(tmp_path):
    gray = textured()[:, :, 0]
    write(tmp_path / "g.png", gray)
    img = read_rgb(tmp_path / "g.png")
    assert img.shape == (120, 320, 3) and np.array_equal(img[:, :, 0], img[:, :, 2])


def test_visits_table_format(tmp_path):
    angles = [[0, 5, -9], [0, 3, 4]]
    (tmp_path / "ground_truth").mkdir()
    (tmp_path / "ground_truth" / "angles.txt").write_text("\n".join(" ".join(map(str, r)) for r in angles) + "\n")
    for place, row in enumerate(angles, start=1):
        for visit, dx in enumerate(row, start=1):
            write(tmp_path / "images" / f"{visit:02d}{place:02d}.png", shifted(textured(seed=place), dx))
    ds = load_visits_table(tmp_path, name="tiny")
    assert len(ds.records) == 6 and len(ds.pairs) == 6
    for pair in ds.pairs:
        assert phase_shift(ds.read_image(pair.map_id), ds.read_image(pair.query_id)) == pytest.approx(pair.gt_px, abs=0.5)
    (tmp_path / "ground_truth" / "angles.txt").write_text("0 5 x\n0 3 4\n")
    with pytest.raises(DataError, match=r"angles.txt:1: non-numeric"):
        load_visits_table(tmp_path)
    (tmp_path / "ground_truth" / "angles.txt").write_text("0 5 -9\n0 3\n")
    with pytest.raises(DataError, match=r"angles.txt:2: 2 visits"):
        load_visits_table(tmp_path)


def test_seasons_format_and_missing_lines(tmp_path):
    for k, dxs in enumerate(([0, 0], [6, -4])):
        for i, dx in enumerate(dxs):
            write(tmp_path / f"season_{k:02d}" / f"{i:09d}.png", shifted(textured(seed=i), dx))
        (tmp_path / f"season_{k:02d}" / "displacements.txt").write_text("".join(f"{dx} 0\n" for dx in dxs))
    ds = load_seasons(tmp_path, name="tiny")
    assert [p.gt_px for p in ds.pairs] == [6, -4]
    assert [p.gt_px for p in load_seasons(tmp_path, reference_season=1).pairs] == [-6, 4]
    for bad in (2, -1, "a"):  # an IndexError (or a silent wrap-around) before
        with pytest.raises(DataError, match=f"dataset.loader.reference_season={bad!r}: expected the index of one of "
                                            "the 2 season folders"):
            load_seasons(tmp_path, reference_season=bad)
    (tmp_path / "season_01" / "displacements.txt").write_text("6 0\n")
    with pytest.raises(DataError, match="1 lines for 2 images"):
        load_seasons(tmp_path)


def test_planetarium_layout_and_sign(planetarium_root):
    ds = load_visits_table(planetarium_root)
    assert (len(ds.records), len(ds.pairs), ds.width, ds.height) == (60, 330, 1024, 384)
    # angles.txt row 1 (place 1): visit 5 is at +140, visit 6 at -64 relative to visit 1.
    by_ids = {(p.map_id, p.query_id): p.gt_px for p in ds.pairs}
    assert by_ids[("p000_t000", "p000_t004")] == 140 and by_ids[("p000_t004", "p000_t005")] == -204


def test_stromovka_layout_and_sign(stromovka_root):
    ds = load_seasons(stromovka_root)
    assert (len(ds.records), len(ds.pairs), ds.width, ds.height) == (202, 101, 1024, 384)
    assert ds.pairs[0].gt_px == -109 and ds.pairs[0].map_id == "p000_t000" and ds.pairs[0].query_id == "p000_t001"


def test_exif_orientation_is_applied(tmp_path):
    """A JPEG stored upside down (EXIF orientation 3) or on its side (6) is read upright, as a viewer shows it."""
    import sys

    from conftest import PROJECT_ROOT

    sys.path.insert(0, str(PROJECT_ROOT / "tests" / "corpus"))
    from make_corpus import flat, jpeg

    upright = flat()[:, :, ::-1]  # flat() is BGR as OpenCV writes it; read_rgb gives RGB
    for orientation, stored in ((3, cv2.rotate(flat(), cv2.ROTATE_180)),
                                (6, cv2.rotate(flat(), cv2.ROTATE_90_COUNTERCLOCKWISE)), (None, flat())):
        path = tmp_path / f"o{orientation}.jpg"
        path.write_bytes(jpeg(stored, orientation))
        img = read_rgb(path).astype(int)
        assert img.shape == upright.shape
        assert np.abs(img - upright).mean() < 3, orientation
    # the orientation tag is what turned it: the stored pixels alone are far from upright
    assert np.abs(cv2.rotate(flat(), cv2.ROTATE_180).astype(int) - flat().astype(int)).mean() > 50


def test_folders_place_collision_and_non_images(tmp_path):
    make_folders(tmp_path)
    (tmp_path / "run1" / "notes.txt").write_text("x")
    ds = load_folders(tmp_path)
    assert ds.name == tmp_path.name and any("notes.txt" in w for w in ds.meta["warnings"])
    (tmp_path / "run1" / "01.png").write_bytes((tmp_path / "run1" / "1.png").read_bytes())
    with pytest.raises(DataError, match="same place 1"):
        load_folders(tmp_path)


def test_a_root_that_does_not_exist_is_named_by_every_loader(tmp_path):
    """Not "times file is missing" or "found 0 season folders": the configured root itself."""
    missing = tmp_path / "nope"
    expected = f"^dataset.loader.root={re.escape(str(missing))}: folder does not exist$"
    for load in (load_folders, load_seasons, load_visits_table):
        with pytest.raises(DataError, match=expected):
            load(missing)
    (tmp_path / "file").write_text("x")
    with pytest.raises(DataError, match="dataset.loader.root=.*file: not a folder$"):
        load_folders(tmp_path / "file")


def test_an_unknown_map_traversal_names_the_key_and_the_traversals(tmp_path):
    make_folders(tmp_path)
    expected = (f"dataset.loader.map_traversal='x': not a traversal of {tmp_path / 'times.csv'} "
                "(it lists run0, run1, run2)")
    for gt in (True, False):  # refused with or without ground truth (it was ignored without)
        if not gt:
            (tmp_path / "ground_truth.csv").unlink()
        with pytest.raises(DataError, match=f"^{re.escape(expected)}$"):
            load_folders(tmp_path, map_traversal="x")
