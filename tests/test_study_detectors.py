"""The two detector studies (stages.detector_crossval, stages.detector_labels): planted answers for their library
functions (landmarks.evaluate.studies.detector_crossval / detector_labels), and the stages on the tiny world."""

from __future__ import annotations

import json
import shutil
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from landmarks.data.records import DataError, ImageRecord
from landmarks.data.synthetic import is_static
from landmarks.detect.world_labels import static_instances
from landmarks.evaluate.studies import detector_crossval as cv
from landmarks.evaluate.studies import detector_labels as dl
from landmarks.masks.quality import MIN_INSTANCE_FRACTION
from landmarks.types.detections import Detections

H, W = 24, 32


def box_mask(y0: int, y1: int, x0: int, x1: int, shape=(H, W)) -> np.ndarray:
    m = np.zeros((1, *shape), bool)
    m[0, y0:y1, x0:x1] = True
    return m


class Planted(torch.nn.Module):
    """A stand-in for the Mask R-CNN that ``landmarks.detect.infer.predict`` runs: it answers each image, in call
    order, with the planted ``(scores, masks)``, keeping the scores above ``roi_heads.score_thresh`` as
    torchvision's heads do."""

    def __init__(self, answers: list[tuple[list[float], np.ndarray]]):
        super().__init__()
        self.weight = torch.nn.Parameter(torch.zeros(1))
        self.roi_heads = SimpleNamespace(score_thresh=0.05)
        self.answers = list(answers)

    def forward(self, images):
        out = []
        for _ in images:
            scores, masks = self.answers.pop(0)
            keep = np.asarray(scores, np.float32) > self.roi_heads.score_thresh
            masks = np.asarray(masks, bool)[keep]
            out.append({"scores": torch.tensor(np.asarray(scores, np.float32)[keep]),
                        "boxes": torch.from_numpy(Detections.from_masks(masks).boxes if len(masks) else
                                                  np.zeros((0, 4), np.float32)),
                        "masks": torch.from_numpy(masks[:, None].astype(np.float32))})
        return out


SETTINGS = cv.CrossvalSettings(min_score=0.5, mask_threshold=0.5, precision="float32", max_images_per_fold=None)
RECORDS = {i: ImageRecord(i, p, t, float(t), c) for i, p, t, c in
           [("a", 0, 0, "day"), ("b", 0, 1, "night"), ("c", 1, 0, "day"), ("d", 1, 1, "night")]}
MASKS = {"a": box_mask(2, 10, 2, 12), "b": box_mask(4, 20, 4, 10), "c": box_mask(10, 20, 16, 30),
         "d": box_mask(0, 8, 20, 30)}
FOLD_MASKS = [{"a": MASKS["a"], "b": MASKS["b"]}, {"c": MASKS["c"], "d": MASKS["d"]}]  # fold 0 trained on a, b


def samples(masks: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.zeros((H, W, 3), np.uint8), masks[i]) for i in sorted(masks)]


def test_the_held_out_images_are_those_only_another_fold_masked():
    shared = {"x": box_mask(0, 4, 0, 4)}
    held = cv.held_out_masks([{**FOLD_MASKS[0], **shared}, {**FOLD_MASKS[1], **shared}, {"z": MASKS["a"]}])
    assert sorted(held[0]) == ["c", "d", "z"] and sorted(held[1]) == ["a", "b", "z"]
    assert sorted(held[2]) == ["a", "b", "c", "d", "x"] and held[2]["x"] is shared["x"]
    assert cv.held_out_masks([FOLD_MASKS[0]]) == [{}]  # one fold: nothing held out


def test_the_bound_on_held_out_images_spreads_over_places_and_traversals():
    records = {f"p{p}_t{t}": ImageRecord(f"p{p}_t{t}", p, t, float(t), None) for p in range(4) for t in range(3)}
    held = {i: MASKS["a"] for i in records}
    picked = cv.spread_held_out(held, records, 4)
    assert len(picked) == 4 and picked == cv.spread_held_out(held, records, 4)
    assert len({records[i].traversal for i in picked}) == 3 and len({records[i].place for i in picked}) >= 2
    assert len(cv.spread_held_out(held, records, None)) == 12
    with pytest.raises(DataError, match="studies.detector_crossval.max_images_per_fold=0"):
        cv.spread_held_out(held, records, 0)


def test_detectors_that_reproduce_the_other_folds_masks_score_one():
    models = {0: Planted([([0.9], MASKS["c"]), ([0.9], MASKS["d"])]),   # fold 0 sees c, d
              1: Planted([([0.9], MASKS["a"]), ([0.9], MASKS["b"])])}
    asked, ticks = [], []
    row = cv.crossval_row(FOLD_MASKS, [0, 1], RECORDS, {i: r.condition for i, r in RECORDS.items()},
                          {"fold0": {"final": {"bbox_map": 0.2, "segm_map": 0.4, "segm_map_50": 0.6}, "n_val": 2},
                           "fold1": {"final": {"bbox_map": 0.4, "segm_map": 0.2, "segm_map_50": 0.6}, "n_val": 3}},
                          SETTINGS, samples, lambda k: asked.append(k) or models[k],
                          progress=lambda n: lambda: ticks.append(n))
    assert asked == [0, 1] and ticks == [2, 2, 2, 2]
    assert row["n_images"] == 4 and row["per_fold"] == {"0": 2, "1": 2}
    assert row["all"]["segm_map"] == pytest.approx(1.0) and row["all"]["bbox_map"] == pytest.approx(1.0)
    assert set(row["by_condition"]) == {"day", "night"} and row["by_condition"]["day"]["n_images"] == 2
    assert row["by_condition"]["night"]["segm_map"] == pytest.approx(1.0)
    assert row["detections_per_image"] == 1.0 and row["masks_per_image"] == 1.0
    assert row["own_validation"] == {"metrics": {"bbox_map": pytest.approx(0.3), "segm_map": pytest.approx(0.3),
                                                 "segm_map_50": pytest.approx(0.6)}, "n_images": 5}


def test_a_fold_that_finds_nothing_halves_the_pooled_recall_and_low_scores_are_not_kept():
    """Fold 1's detector scores its images below min_score: they count as found nothing; the pooled mask mAP is
    that of recall 1/2 at precision 1 (COCO's 101-point interpolation: 51/101)."""
    models = {0: Planted([([0.9], MASKS["c"]), ([0.9], MASKS["d"])]),
              1: Planted([([0.4], MASKS["a"]), ([0.3], MASKS["b"])])}
    row = cv.crossval_row(FOLD_MASKS, [0, 1], RECORDS, {i: r.condition for i, r in RECORDS.items()},
                          {"fold0": {"final": {"bbox_map": 0, "segm_map": 0, "segm_map_50": 0}}}, SETTINGS, samples,
                          models.__getitem__)
    assert row["detections_per_image"] == 0.5
    assert row["all"]["segm_map"] == pytest.approx(51 / 101, abs=1e-3)
    assert row["by_condition"]["day"]["segm_map"] == pytest.approx(51 / 101, abs=1e-3)


def test_one_fold_holds_nothing_out_and_runs_no_detector():
    row = cv.crossval_row([FOLD_MASKS[0]], [0], RECORDS, {}, {"fold0": {"final": {"bbox_map": 0.1, "segm_map": 0.2,
                                                                                  "segm_map_50": 0.3}, "n_val": 1}},
                          SETTINGS, samples, lambda k: pytest.fail("no detector should run"))
    assert row["n_images"] == 0 and row["all"] is None and row["detections_per_image"] is None
    assert row["by_condition"] == {} and row["own_validation"]["n_images"] == 1
    md = cv.markdown("toy", {"m": {"0": row}}, 1, ["n seed 0: no models"])
    assert "| m | 0 | 0 | - |" in md and "No held-out images: one fold" in md and "- n seed 0: no models" in md


def planted_labels() -> np.ndarray:
    """40 x 80: sky above, ground below, a building (5), a tree (7) and a car (1003), as tests/test_world_labels.py."""
    labels = np.zeros((40, 80), np.int32)
    labels[20:] = 1
    labels[4:20, 4:24] = 5
    labels[8:24, 40:48] = 7
    labels[16:24, 64:76] = 1003
    return labels


def test_detections_equal_to_the_static_instances_score_one_and_nothing_scores_zero():
    labels, shape = planted_labels(), (40, 80)
    settings = dl.LabelSettings(max_area_fraction=1 / 3, max_mask_images=None)
    truth = static_instances(labels, is_static, shape, MIN_INSTANCE_FRACTION, settings.max_area_fraction)
    assert len(truth) == 2  # the building and the tree (not the ground, not the car)
    found = {"d": Detections.from_masks(truth), "n": Detections.empty(*shape)}
    out = dl.label_scores(found, lambda _: labels, {"d": "day", "n": "night"}, shape, settings)
    assert set(out) == {"all", "day", "night"}
    day, night = out["day"], out["night"]
    assert day["segm_map"] == pytest.approx(1.0) and day["recall"] == 1.0 and day["on_dynamic"] == 0.0
    assert day["on_static"] == 1.0 and day["instances_per_image"] == 2
    assert night["recall"] == 0.0 and night["on_static"] is None and night["detections_per_image"] == 0
    assert out["all"]["recall"] == 0.5 and out["all"]["n_images"] == 2
    json.dumps(out, allow_nan=False)  # what the stage writes: no NaN
    md = dl.markdown("toy", {"m": {"masks": out, "detector": {"0": out}}})
    assert "| m | masks | day | 1 | 2.00 | 2.00 |" in md and "| m | detector, seed 0 | night | 1 | 0.00 |" in md


def test_the_masks_row_downsamples_the_masks_drops_what_vanishes_and_keeps_the_bound():
    records = {f"i{k}": ImageRecord(f"i{k}", k, 0, 0.0, None) for k in range(5)}
    big = np.zeros((2, 2 * H, 2 * W), bool)
    big[0, 4:20, 4:24] = True
    big[1, 30, 30] = True  # one working-resolution pixel: gone at the evaluation size
    folds = [{i: big for i in list(records)[:3]}, {i: big[:1] for i in list(records)[2:]}]
    out = dl.mask_detections(folds, records, (H, W), None)
    assert sorted(out) == list(records) and len(out["i2"]) == 1 and out["i2"].image_shape == (H, W)
    assert out["i0"].masks[0].sum() == 8 * 10 and (out["i0"].scores == 1).all()
    assert len(dl.mask_detections(folds, records, (H, W), 2)) == 2
    by_fold = {0: {"b": (Detections.empty(H, W), 0.0), "a": (Detections.empty(H, W), 0.0)},
               1: {"c": (Detections.empty(H, W), 0.0)}}
    assert list(dl.evaluation_detections(by_fold, {0: ["a", "b"], 1: ["c"]})) == ["a", "b", "c"]


# -- the stages on the tiny world (conftest's `tiny`: optflow's masks, model and detections; one fold) ----------------

def test_detector_labels_writes_its_tables_equal_to_the_infer_stages_and_the_same_bytes_twice(tiny, tmp_path):
    from tiny import run_stage_inprocess

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    run = run_stage_inprocess("detector_labels", results)
    assert "note: temporal seed 0: no detections" in run.stdout and "optflow seed 0: " in run.stdout
    folder = results / "synthetic" / "studies"
    doc = json.loads((folder / "detector_labels.json").read_text())
    assert list(doc["methods"]) == ["optflow"] and "temporal seed 0: no detections" in doc["left_out"]
    world = json.loads((results / "synthetic/seeds/0/detections/optflow/world_labels.json").read_text())
    assert doc["methods"]["optflow"]["detector"]["0"] == world
    assert doc["methods"]["optflow"]["masks"]["all"]["n_images"] > 0
    md = (folder / "detector_labels.md").read_text()
    assert "| optflow | masks | all |" in md and "| optflow | detector, seed 0 | all |" in md
    first = {p.name: p.read_bytes() for p in folder.iterdir()}
    run_stage_inprocess("detector_labels", results)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == first


def test_detector_labels_fails_in_one_line_without_detections_or_labels(tiny, tmp_path):
    from tiny import run_stage_inprocess

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    run = run_stage_inprocess("detector_labels", results, "+method=temporal", check=False)
    assert run.returncode == 2 and run.error.startswith("error: no detections of temporal for seeds [0]")
    assert "python -m stages.infer" in run.error
    shutil.rmtree(results / "synthetic" / "rectified" / "labels")
    run = run_stage_inprocess("detector_labels", results, check=False)
    assert run.returncode == 2 and "no label images" in run.error
    assert not (results / "synthetic" / "studies").exists()


def test_detector_crossval_writes_its_tables_and_fails_in_one_line_without_models(tiny, tmp_path):
    from tiny import run_stage_inprocess

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    run = run_stage_inprocess("detector_crossval", results)
    assert "note: temporal seed 0: no models" in run.stdout and "optflow seed 0: 0 held-out images" in run.stdout
    folder = results / "synthetic" / "studies"
    doc = json.loads((folder / "detector_crossval.json").read_text())
    row = doc["methods"]["optflow"]["0"]
    trained = json.loads((results / "synthetic/seeds/0/models/optflow/metrics.json").read_text())
    assert row["n_images"] == 0 and row["own_validation"]["n_images"] == trained["fold0"]["n_val"]
    assert doc["n_folds"] == 1 and doc["settings"]["max_images_per_fold"] == 60 and doc["settings"]["min_score"] == 0.5
    md = (folder / "detector_crossval.md").read_text()
    assert "| optflow | 0 | 0 |" in md and "- temporal seed 0: no models" in md
    first = {p.name: p.read_bytes() for p in folder.iterdir()}
    run_stage_inprocess("detector_crossval", results)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == first
    run = run_stage_inprocess("detector_crossval", results, "+method=temporal", check=False)
    assert run.returncode == 2 and run.error.startswith("error: no trained detectors of temporal for seeds [0]")
    assert "python -m stages.train" in run.error


def test_detector_crossval_runs_a_folds_detector_on_at_most_the_bound_of_its_held_out_images(tiny, tmp_path,
                                                                                           monkeypatch):
    """The tiny world has one fold; a second is planted whose masks are fold 0's and two evaluation images' more: fold
    0 holds those two out, of which ``max_images_per_fold`` (1) is scored with fold 0's detector; fold 1 holds none
    out, so its detector (absent) is never loaded."""
    from tiny import run_stage_inprocess

    import stages.detector_crossval as stage
    from landmarks.artifacts.rectified import Rectified
    from landmarks.data.split import Fold

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    (real,) = json.loads((results / "synthetic/rectified/folds.json").read_text())
    monkeypatch.setattr(Rectified, "folds", property(lambda self: [
        Fold(real["index"], tuple(real["train_ids"]), tuple(real["eval_pair_ids"])), Fold(1, (), ())]))
    load = stage.load_masks

    def planted(path, rect):
        own = load(path.with_name("fold0.json"), rect)
        if path.name != "fold1.json":
            return own
        others = sorted(set(rect.record_by_id) - set(own))[:2]
        return {**own, **{i: m for i, m in zip(others, own.values())}}
    monkeypatch.setattr(stage, "load_masks", planted)
    run_stage_inprocess("detector_crossval", results, "+method=optflow", "studies.detector_crossval.max_images_per_fold=1")
    doc = json.loads((results / "synthetic/studies/detector_crossval.json").read_text())
    row = doc["methods"]["optflow"]["0"]
    assert doc["n_folds"] == 2 and doc["settings"]["max_images_per_fold"] == 1
    assert row["per_fold"] == {"0": 1, "1": 0} and row["held_out_available"] == {"0": 2, "1": 0}
    assert row["n_images"] == 1 and row["masks_per_image"] > 0 and 0 <= row["all"]["segm_map"] <= 1
