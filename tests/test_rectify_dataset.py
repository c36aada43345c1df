"""Rectifying a whole dataset (landmarks.data.rectify_dataset) and its artifact's writer beside its reader
(landmarks.artifacts.rectified): checked parameters, the plan's tables, the images handed to the writer, meta.json
and the identity. The rectify stage's command line and its one-line errors: tests/test_bad_inputs.py."""

from __future__ import annotations

import hashlib
import json

import cv2
import numpy as np
import pytest

from landmarks.artifacts import ArtifactError
from landmarks.artifacts.rectified import Rectified, write_rectified
from landmarks.data.conditions import SunConditions
from landmarks.data.records import DataError, Dataset, ImageRecord, Pair
from landmarks.data.rectify import Calibration
from landmarks.data.rectify_dataset import (
    RectifyParams,
    calibration_from,
    plan_rectify,
    rectify_images,
    rectify_params,
)
from landmarks.data.split import Fold, TemporalCut

WIDTH, HEIGHT = 40, 20


def decode_png(data: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)


def image_of(image_id: str) -> np.ndarray:
    seed = sum(map(ord, image_id))
    return np.random.default_rng(seed).integers(0, 255, (HEIGHT, WIDTH, 3), dtype=np.uint8)


def labels_of(image_id: str) -> np.ndarray:
    labels = np.zeros((HEIGHT, WIDTH), np.int32)
    labels[:, WIDTH // 2:] = 1000 + sum(map(ord, image_id)) % 7  # a dynamic object on the right
    return labels


def small_dataset(with_labels: bool = False, **meta) -> Dataset:
    """3 places x 3 traversals, each repeat paired with the first traversal (gt = 4 px per traversal)."""
    records = tuple(ImageRecord(f"p{p}_t{t}", p, t, 1_650_000_000.0 + 6 * 3600.0 * t) for p in range(3) for t in range(3))
    pairs = tuple(Pair(k, f"p{p}_t0", f"p{p}_t{t}", 4.0 * t)
                  for k, (p, t) in enumerate((p, t) for p in range(3) for t in (1, 2)))
    return Dataset("small", records, pairs, WIDTH, HEIGHT, image_of, labels_of if with_labels else None, dict(meta))


@pytest.mark.parametrize("key, value", [("width", 0), ("width", -5), ("width", 1.5), ("width", "abc"), ("width", None),
                                        ("width", True), ("width", float("nan")), ("height", 0), ("height", "abc"),
                                        ("pyramid_levels", -1), ("pyramid_levels", 0.5), ("pyramid_levels", [1])])
def test_rectify_params_name_the_key_in_one_line(key, value):
    config = {"width": 64, "height": None, "pyramid_levels": 1, key: value}
    with pytest.raises(DataError) as exc:
        rectify_params(config)
    minimum = 0 if key == "pyramid_levels" else 1
    assert str(exc.value) == f"rectify.{key}={value!r}: expected an integer >= {minimum}"


def test_rectify_params_accept_integers_in_any_spelling():
    assert rectify_params({"width": "64", "height": 32.0, "pyramid_levels": 0}) == RectifyParams(64, 32, 0)
    assert rectify_params({"width": 640, "height": None, "pyramid_levels": 1, "reference_width": 320}) == \
        RectifyParams(640, None, 1)


def test_calibration_is_checked_and_optional():
    assert calibration_from(None) is None and calibration_from({}) is None
    good = {"camera_matrix": [[100, 0, 20], [0, 100, 10], [0, 0, 1]], "distortion": [0.1, 0, 0, 0, 0]}
    cal = calibration_from(good)
    assert cal == Calibration(((100.0, 0.0, 20.0), (0.0, 100.0, 10.0), (0.0, 0.0, 1.0)), (0.1, 0.0, 0.0, 0.0, 0.0))
    for bad, words in [({**good, "camera_matrix": [[1, 0, 0], [0, 1, 0]]}, "dataset.calibration.camera_matrix: expected"),
                       ({**good, "camera_matrix": [[0, 0, 0], [0, 1, 0], [0, 0, 1]]}, "positive fx, fy"),
                       ({**good, "distortion": [0.1, 0.2, 0.3]}, "dataset.calibration.distortion: expected 4, 5, 8"),
                       ({**good, "distortion": ["a"]}, "dataset.calibration.distortion: not a list of numbers"),
                       ({"camera_matrix": good["camera_matrix"]}, "dataset.calibration: expected")]:
        with pytest.raises(DataError, match=words):
            calibration_from(bad)


def test_plan_scales_the_ground_truth_to_the_evaluation_width_and_labels_conditions():
    dataset = small_dataset()
    plan = plan_rectify(dataset, TemporalCut(1), RectifyParams(80, None, 1))
    assert plan.size == (80, 40) and plan.eval_width == 40 and plan.scale == 1.0  # 40 px source -> 40 px evaluation
    assert list(plan.pairs["gt_source_px"]) == [4.0, 8.0] * 3 and list(plan.pairs["gt_px"]) == [4.0, 8.0] * 3
    plan = plan_rectify(dataset, TemporalCut(1), RectifyParams(20, 16, 2))
    assert plan.size == (20, 16) and plan.eval_width == 5 and plan.scale == 20 / 40 / 4
    assert list(plan.pairs["gt_px"]) == [1.0 / 8 * g for g in [4.0, 8.0] * 3]
    assert "condition" not in plan.records and "condition" not in plan.pairs
    assert [f.eval_pair_ids for f in plan.folds] == [(1, 3, 5)]  # the traversal-2 queries
    labelled = plan_rectify(dataset, TemporalCut(1), RectifyParams(40, None, 1), condition_rule=SunConditions(50.0))
    assert set(labelled.records["condition"]) <= {"day", "twilight", "night"}
    assert list(labelled.pairs.columns) == ["pair_id", "map_id", "query_id", "gt_px", "gt_source_px", "map_condition",
                                            "query_condition", "condition", "cross"]
    row = labelled.pairs.iloc[0]
    assert row["condition"] == f"{row['map_condition']}-{row['query_condition']}"


def test_plan_refuses_a_split_that_leaks_or_evaluates_nothing():
    dataset = small_dataset()
    with pytest.raises(DataError, match="the split evaluates none of them"):
        plan_rectify(dataset, lambda ds: [Fold(0, ("p0_t0",), ())], RectifyParams(40, None, 1))
    with pytest.raises(DataError):  # trains on one of its own evaluation queries
        plan_rectify(dataset, lambda ds: [Fold(0, ("p0_t1",), (0,))], RectifyParams(40, None, 1))



def test_plan_names_held_out_traversals_without_ground_truth():
    """Ground truth for the first two traversals only, the third held out: the line says so, and what to do."""
    full = small_dataset(source="/data/garden", traversals=["a", "b", "c"], ground_truth_file="ground_truth.csv")
    dataset = Dataset(full.name, full.records, tuple(p for p in full.pairs if p.query_id.endswith("_t1")), WIDTH,
                      HEIGHT, image_of, meta=full.meta)
    with pytest.raises(DataError, match=r"^/data/garden: 3 pairs with ground truth, but the held-out traversals \(c\) "
                                        r"have no rows in ground_truth.csv; add them or lower "
                                        r"dataset.split.n_eval_traversals$"):
        plan_rectify(dataset, TemporalCut(1), RectifyParams(40, None, 1))


def test_rectify_images_hands_every_image_and_its_labels_to_the_writer():
    plan = plan_rectify(small_dataset(with_labels=True), TemporalCut(1), RectifyParams(20, None, 1))
    written = {}
    digests, files, notes = rectify_images(plan, lambda i, image, labels: written.setdefault(i, (image, labels)))
    assert notes == []
    assert set(written) == set(digests) == set(files) == {r.image_id for r in plan.dataset.records}
    assert files["p1_t2"] == {"image": hashlib.sha256(written["p1_t2"][0]).hexdigest(),
                              "labels": hashlib.sha256(written["p1_t2"][1]).hexdigest()}
    image, labels = written["p1_t2"]
    assert decode_png(image).shape == (10, 20, 3)
    # Nearest neighbour: the label ids survive the resize unblended.
    assert set(np.unique(decode_png(labels))) == set(np.unique(labels_of("p1_t2")))
    assert rectify_images(plan, lambda *a: None)[0] == digests  # the digests are the content's


def test_write_rectified_round_trips_through_the_reader(tmp_path):
    dataset = small_dataset(with_labels=True, source="/somewhere/small", warnings=["w"], frame_rate=2.0,
                            world=object())
    plan = plan_rectify(dataset, TemporalCut(1), RectifyParams(20, None, 1))
    identity, image_warnings = write_rectified(tmp_path / "a", plan, source="data/small")
    assert image_warnings == []
    rect = Rectified.open(tmp_path / "a")
    assert rect.identity == identity and rect.has_labels()
    assert [p.gt_px for p in rect.pairs] == list(plan.pairs["gt_px"])
    assert [f.eval_pair_ids for f in rect.folds] == [f.eval_pair_ids for f in plan.folds]
    assert rect.image("p2_t1").shape == (10, 20, 3) and rect.eval_image("p2_t1").shape == (5, 10, 3)
    meta = json.loads((tmp_path / "a" / "meta.json").read_text())
    assert meta["source"] == "data/small" and meta["source_meta"] == {"frame_rate": 2.0}
    assert meta["warnings"] == ["w"] and meta["working_size"] == [20, 10] and meta["eval_width"] == 10
    assert (meta["n_images"], meta["n_pairs"], meta["n_eval_pairs"], meta["n_folds"]) == (9, 6, 3, 1)
    # The identity is a content hash: the same inputs give the same one anywhere; other parameters another one.
    assert write_rectified(tmp_path / "b", plan, source="elsewhere")[0] == identity
    other = plan_rectify(dataset, TemporalCut(1), RectifyParams(20, None, 0))
    assert write_rectified(tmp_path / "c", other, source="data/small")[0] != identity


@pytest.mark.parametrize("change", ["resized", "replaced", "truncated", "unrecorded"])
def test_a_rectified_file_changed_after_rectify_is_refused_in_one_line(tmp_path, change):
    """Every rectified image and label image is checked against the sha256 rectify recorded (files.json) before
    use: a resized copy, another image, a truncated file or a file rectify never wrote gives one line naming it and
    the command that rebuilds the artifact, never a silent use."""
    plan = plan_rectify(small_dataset(with_labels=True), TemporalCut(1), RectifyParams(20, None, 1))
    write_rectified(tmp_path / "a", plan, source="data/small")
    rect = Rectified.open(tmp_path / "a")
    image = rect.image("p1_t2")  # untouched: read as written
    path = rect.image_path("p1_t2")
    if change == "resized":
        path.write_bytes(cv2.imencode(".png", cv2.resize(image, (10, 5)))[1].tobytes())
    elif change == "replaced":
        path.write_bytes(cv2.imencode(".png", np.ascontiguousarray(image[::-1]))[1].tobytes())  # same size
    elif change == "truncated":
        path.write_bytes(path.read_bytes()[:40])
    else:
        digests = json.loads((tmp_path / "a" / "files.json").read_text())
        del digests["p1_t2"]
        (tmp_path / "a" / "files.json").write_text(json.dumps(digests))
    fresh = Rectified.open(tmp_path / "a")
    with pytest.raises(ArtifactError) as err:
        fresh.image("p1_t2")
    line = str(err.value)
    assert "\n" not in line and str(path) in line and "python -m stages.rectify dataset=small" in line
    assert fresh.eval_image("p2_t1").shape == (5, 10, 3)  # the others still read


def test_a_changed_label_image_is_refused_and_an_old_artifact_is_read_unchecked(tmp_path):
    plan = plan_rectify(small_dataset(with_labels=True), TemporalCut(1), RectifyParams(20, None, 1))
    write_rectified(tmp_path / "a", plan, source="data/small")
    labels = tmp_path / "a" / "labels" / "p0_t0.png"
    labels.write_bytes((tmp_path / "a" / "labels" / "p1_t0.png").read_bytes())
    with pytest.raises(ArtifactError, match="p0_t0.png: changed since rectify wrote it"):
        Rectified.open(tmp_path / "a").labels("p0_t0")
    (tmp_path / "a" / "files.json").unlink()  # an artifact from before the digests were recorded
    assert Rectified.open(tmp_path / "a").labels("p0_t0").dtype == np.int32
