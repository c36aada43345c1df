"""The per-fold drivers (landmarks.detect.train_folds / infer_folds), checkpoints and detector building, on a
hand-made rectified artifact: the detector trains and detects at the evaluation size, whatever the pyramid levels."""

import json
from functools import partial

import numpy as np
import pandas as pd
import pytest
import torch
from confs import step_guards
from conftest import PROJECT_ROOT
from omegaconf import OmegaConf

from landmarks.artifacts.layout import Layout
from landmarks.artifacts.rectified import Rectified
from landmarks.data.imageio import encode_png
from landmarks.data.rectify import pyramid_size
from landmarks.detect.checkpoint import checkpoint_path, load_checkpoint, save_torch, training_key
from landmarks.detect.detector import DetectorSpec, build_detector, load_detector
from landmarks.detect.infer_folds import InferenceSettings, detect_method
from landmarks.detect.model import build_model
from landmarks.detect.train_folds import TrainingSettings, load_masks, train_method, training_samples
from landmarks.detect.weights import WeightsError
from landmarks.masks.coco import to_coco
from landmarks.types.rle import detections_from_dict

WORKING = (128, 64)  # width, height
NAMES = OmegaConf.to_container(OmegaConf.load(PROJECT_ROOT / "conf" / "pipeline.yaml").layout)  # the results layout
SMALL = dict(min_size=16, max_size=64, anchor_sizes=(4, 8, 16, 32, 64), rpn_pre_nms_top_n_train=50,
             rpn_pre_nms_top_n_test=50, rpn_post_nms_top_n_train=20, rpn_post_nms_top_n_test=20,
             rpn_batch_size_per_image=16, box_batch_size_per_image=8, box_detections_per_img=5, box_score_thresh=0.0)


def tiny_world(tmp_path, levels: int) -> tuple[Layout, Rectified]:
    """Six working-resolution images (three places, two traversals: day and night), one fold, and optflow masks
    for them."""
    rng = np.random.default_rng(0)
    layout = Layout(tmp_path / "synthetic", NAMES, 0, "none")
    root = layout.rectified
    (root / "images").mkdir(parents=True)
    records = [{"image_id": f"p{p}_t{t}", "place": p, "traversal": t, "time": float(t), "condition": ("day", "night")[t]}
               for p in range(3) for t in (0, 1)]
    masks = {}
    for r in records:
        img = rng.integers(0, 80, (WORKING[1], WORKING[0], 3), dtype=np.uint8)
        img[16:48, 32:96] = (230, 200, 40)
        (root / "images" / f"{r['image_id']}.png").write_bytes(encode_png(img))
        m = np.zeros((1, WORKING[1], WORKING[0]), bool)
        m[0, 16:48, 32:96] = True
        masks[r["image_id"]] = m
    pd.DataFrame(records).to_csv(root / "records.csv", index=False)
    pd.DataFrame({"pair_id": [0, 1, 2], "map_id": ["p0_t0", "p1_t0", "p2_t0"], "query_id": ["p0_t1", "p1_t1", "p2_t1"],
                  "gt_px": [0.0, 1.0, 2.0]}).to_csv(root / "pairs.csv", index=False)
    (root / "folds.json").write_text(json.dumps([{"index": 0, "train_ids": [r["image_id"] for r in records],
                                                  "eval_pair_ids": [0, 1, 2]}]))
    (root / "meta.json").write_text(json.dumps({
        "dataset": "synthetic", "working_size": list(WORKING), "pyramid_levels": levels,
        "eval_width": pyramid_size(*WORKING, levels)[0]}))
    (layout.masks_of("optflow")).mkdir(parents=True)
    (layout.masks_of("optflow") / "fold0.json").write_text(json.dumps(to_coco(masks, {i: i for i in masks})))
    return layout, Rectified.open(root)


def settings(tmp_path, **train) -> TrainingSettings:
    train = {"epochs": 1, "batch_size": 2, "lr": 0.005, "warmup_iters": 2, "val_fraction": 0.34, "skip_empty": False,
             "device": "cpu", "threads": 1, "precision": "float32", "channels_last": False, "lr_schedule": "step",
             "early_stop_patience": 0, "early_stop_metric": "segm_map", "augment": {"enabled": False},
             "start": "imagenet", **step_guards(), **train}
    return TrainingSettings.of(train, {"name": "small"}, 0, tmp_path / "ckpt")


SPEC = DetectorSpec(partial(build_model, **SMALL), None, 0)


def test_with_two_pyramid_levels_training_and_detection_run_at_the_evaluation_size(tmp_path):
    layout, rect = tiny_world(tmp_path, levels=2)
    eval_shape = rect.eval_image("p0_t0").shape
    assert eval_shape == (16, 32, 3)  # 128 x 64 working, two levels down
    samples = training_samples(rect, load_masks(layout.masks_of("optflow") / "fold0.json", rect))
    assert {s[0].shape for s in samples} == {eval_shape}
    assert {s[1].shape[1:] for s in samples} == {eval_shape[:2]} and all(len(s[1]) == 1 for s in samples)

    results = train_method(layout, rect, "optflow", SPEC, settings(tmp_path))
    assert results["fold0"]["n_images"] == 6 and results["fold0"]["epochs"] == 1
    # The validation mAP per condition of the validation images, which the day/night labels split.
    by = results["fold0"]["final_by_condition"]
    assert set(by) <= {"day", "night"} and sum(m["n_val"] for m in by.values()) == results["fold0"]["n_val"] == 2
    assert all(set(m) == {"bbox_map", "bbox_map_50", "segm_map", "segm_map_50", "n_val"} for m in by.values())
    assert results["fold0"]["best_epoch"] == results["fold0"]["model_epoch"] == results["fold0"]["stopped_epoch"] == 1
    models = layout.model_of("optflow")
    # the seconds per epoch go to the train stage's timing file, the rest to metrics.json (issue 30)
    seconds = {fold: {"seconds_per_epoch": r.pop("seconds_per_epoch")} for fold, r in results.items()}
    assert json.loads((models / "metrics.json").read_text()) == json.loads(json.dumps(results))
    assert json.loads(layout.training_timing("optflow").read_text()) == seconds
    assert (layout.training_of("optflow") / "fold0").is_dir()  # the DVCLive curves
    assert not list((tmp_path / "ckpt").rglob("*.pt"))  # the finished model replaces its checkpoints

    summary = detect_method(layout, rect, "optflow", SPEC, InferenceSettings(0.0, 1.0, 0.5, "float32"))
    assert len(summary.counts) == 6 and "detections/image over 6 images" in summary.line("optflow")
    found = json.loads((layout.detections_of("optflow") / "fold0.json").read_text())
    assert sorted(found) == sorted(r.image_id for r in rect.records)
    assert {detections_from_dict(v).image_shape for v in found.values()} == {eval_shape[:2]}
    assert (layout.detections_of("optflow") / "gallery.png").is_file()


def test_image_conditions_come_from_records_csv_or_are_none(tmp_path):
    _, rect = tiny_world(tmp_path, levels=1)
    assert rect.conditions == {f"p{p}_t{t}": ("day", "night")[t] for p in range(3) for t in (0, 1)}
    pd.read_csv(rect.root / "records.csv").drop(columns="condition").to_csv(rect.root / "records.csv", index=False)
    assert Rectified(rect.root).conditions is None


def test_training_key_names_what_the_training_depends_on(tmp_path):
    masks = tmp_path / "fold0.json"
    masks.write_text("{}")
    base = settings(tmp_path)
    key = training_key(base.depends_on, masks, 0)
    assert len(key) == 16 and key == training_key(settings(tmp_path).depends_on, masks, 0)
    assert key != training_key(base.depends_on, masks, 1)
    assert key != training_key(settings(tmp_path, epochs=2).depends_on, masks, 0)
    # where checkpoints go, and the threads' placement among the keys, do not change what is trained
    moved = TrainingSettings.of({**base.depends_on["train"], "checkpoints": "elsewhere"}, {"name": "small"}, 0,
                                tmp_path / "elsewhere")
    assert training_key(moved.depends_on, masks, 0) == key
    masks.write_text('{"images": []}')
    assert training_key(base.depends_on, masks, 0) != key
    assert checkpoint_path(tmp_path, "synthetic", "optflow", "fold0", key) == \
        tmp_path / "synthetic" / "optflow" / f"fold0-{key}.pt"


def test_a_damaged_checkpoint_is_reported_removed_and_ignored(tmp_path, capsys):
    path = tmp_path / "fold0-abc.pt"
    assert load_checkpoint(path) is None
    path.write_bytes(b"not a checkpoint")
    assert load_checkpoint(path) is None and not path.exists()
    assert f"warning: {path}: unreadable checkpoint" in capsys.readouterr().err
    save_torch(path, {"epoch": 1})  # readable, but not a training state
    assert load_checkpoint(path) is None and not path.exists()
    state = {"epoch": 2, "model": {}, "optimizer": {}, "history": [{"loss": 1.0}]}
    save_torch(path, state)
    assert load_checkpoint(path) == state


def test_detector_is_seeded_and_loads_only_weights_that_fit(tmp_path):
    a, b = build_detector(SPEC), build_detector(SPEC)
    assert all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values()))
    with pytest.raises(WeightsError, match="weights file missing; run `python -m stages.fetch_weights`"):
        build_detector(DetectorSpec(SPEC.builder, tmp_path / "absent.pth", 0))
    path = tmp_path / "fold0.pt"
    save_torch(path, a.state_dict())
    loaded = load_detector(SPEC, path)
    assert not loaded.training and all(torch.equal(x, y) for x, y in zip(a.state_dict().values(),
                                                                           loaded.state_dict().values()))
    save_torch(path, {"backbone.body.0.weight": torch.zeros(1)})
    with pytest.raises(WeightsError, match="does not fit the configured model"):
        load_detector(SPEC, path)


# --- one line naming the file, the cause and the command (issue: review of the messages) ---------------------

RECORDING = "dataset=folders dataset.loader.root=/data/run"


def test_no_masked_training_image_under_skip_empty_says_so(tmp_path):
    from landmarks.detect.train_folds import TrainingFailed

    layout, rect = tiny_world(tmp_path, levels=1)
    masks = layout.masks_of("optflow") / "fold0.json"
    empty = {r.image_id: np.zeros((0, WORKING[1], WORKING[0]), bool) for r in rect.records}
    masks.write_text(json.dumps(to_coco(empty, {i: i for i in empty})))
    with pytest.raises(TrainingFailed) as exc:
        train_method(layout, rect, "optflow", SPEC, settings(tmp_path, skip_empty=True))
    assert str(exc.value) == (f"{masks}: no training image of fold 0 has a mask (train.skip_empty=true drops them); "
                              f"see {layout.masks_of('optflow') / 'gallery.png'}")


def test_a_checkpoint_of_other_settings_is_reported_removed_and_training_starts_over(tmp_path, capsys):
    """The checkpoint's name holds the configured settings, not the precision ``auto`` resolved to: a checkpoint of
    another precision is treated as a damaged one, and the model is the one trained from the start."""
    layout, rect = tiny_world(tmp_path, levels=1)
    reference = train_method(layout, rect, "optflow", SPEC, settings(tmp_path))["fold0"]
    s = settings(tmp_path)
    key = training_key(s.depends_on, layout.masks_of("optflow") / "fold0.json", 0)
    planted = checkpoint_path(s.checkpoints, "synthetic", "optflow", "fold0", key)
    save_torch(planted, {"epoch": 1, "model": {}, "optimizer": {}, "history": [], "config": {"precision": "bfloat16"}})
    got = train_method(layout, rect, "optflow", SPEC, s)["fold0"]
    err = capsys.readouterr().err
    assert f"warning: {planted}: checkpoint of other training settings (" in err and "precision" in err
    assert "removed, training optflow fold 0 from the start" in err and not planted.exists()
    assert got["final"] == reference["final"] and got["epochs"] == reference["epochs"]


def test_resume_or_restart_only_restarts_on_other_settings(tmp_path):
    import inspect

    import landmarks.detect.train as train_module
    from landmarks.detect.checkpoint import OTHER_SETTINGS, resume_or_restart

    assert f'"{OTHER_SETTINGS}: ' in inspect.getsource(train_module)  # fit's words, which it recognises
    path = tmp_path / "fold0-k.pt"
    save_torch(path, {"epoch": 1, "model": {}, "optimizer": {}, "history": []})

    def diverges(state):
        raise ValueError("loss is nan")

    with pytest.raises(ValueError, match="loss is nan"):
        resume_or_restart(path, diverges)
    assert path.exists()  # not a settings problem: the checkpoint stays


def test_missing_inputs_of_training_name_the_command_with_method_seed_and_dataset(tmp_path):
    from landmarks.detect.train_folds import TrainingFailed

    layout, rect = tiny_world(tmp_path, levels=1)
    rect = Rectified.open(rect.root, RECORDING)
    with pytest.raises(Exception) as exc:
        load_masks(layout.masks_of("temporal") / "fold0.json", rect)
    assert f"run `python -m stages.generate_masks {RECORDING} +method=temporal` first" in str(exc.value)
    with pytest.raises(TrainingFailed) as exc:
        train_method(layout.for_seed(2), rect, "optflow", SPEC, settings(tmp_path, start="pooled"))
    assert f"run `python -m stages.pretrain {RECORDING} +method=optflow seed=2 train.start=pooled`" in str(exc.value)
    missing = layout.for_seed(2).model_of("optflow") / "fold0.pt"
    with pytest.raises(Exception, match=r"run `python -m stages.train \+method=optflow seed=2` first"):
        load_detector(DetectorSpec(SPEC.builder, None, 2), missing)
