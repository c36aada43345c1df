"""The pooled start of a small real set's detector (issue 19): leave the target out, pool the sources' masks of every
fold, retrain only when the digest changes, and train_fold starting from the pooled weights."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from test_detect_folds import NAMES, SPEC, settings
from tiny import run_stage, run_stage_inprocess

from landmarks.artifacts.layout import Layout
from landmarks.artifacts.rectified import Rectified
from landmarks.data.imageio import encode_png
from landmarks.data.rectify import pyramid_size
from landmarks.detect import train_folds
from landmarks.detect.checkpoint import save_torch
from landmarks.detect.detector import DetectorSpec, build_detector
from landmarks.detect.pooled import (
    PooledSource,
    pooled_digest,
    pooled_samples,
    pooled_sources,
    recorded_digest,
    train_pooled,
)
from landmarks.detect.start_marker import IMAGENET_MARKER
from landmarks.detect.train_folds import POOLED_WEIGHTS, TrainingFailed, train_fold
from landmarks.masks.coco import to_coco

WORKING = (128, 64)
FOLDS = [[0, 1], [1, 2]]  # each fold's training places: place 1 is in both folds' masks


def world(results: Path, name: str, value: int) -> PooledSource:
    """A dataset ``name`` under ``results``: three places x two traversals, every image's background in
    ``[value, value + 40)`` (noise: a flat image makes training diverge) so a sample shows which dataset it came from,
    a yellow landmark, two folds, optflow masks of each fold's training images only."""
    rng = np.random.default_rng(value)
    layout = Layout(results / name, NAMES, 0, "none")
    root = layout.rectified
    (root / "images").mkdir(parents=True)
    records = [{"image_id": f"{name}_p{p}_t{t}", "place": p, "traversal": t, "time": float(t)}
               for p in range(3) for t in (0, 1)]
    for r in records:
        img = rng.integers(value, value + 40, (WORKING[1], WORKING[0], 3), dtype=np.uint8)
        img[16:48, 32:96] = (230, 200, 40)
        (root / "images" / f"{r['image_id']}.png").write_bytes(encode_png(img))
    pd.DataFrame(records).to_csv(root / "records.csv", index=False)
    pd.DataFrame({"pair_id": [0, 1, 2], "map_id": [f"{name}_p{p}_t0" for p in range(3)],
                  "query_id": [f"{name}_p{p}_t1" for p in range(3)], "gt_px": [0.0, 1.0, 2.0]}
                 ).to_csv(root / "pairs.csv", index=False)
    folds = [{"index": k, "train_ids": [r["image_id"] for r in records if r["place"] in places],
              "eval_pair_ids": [p for p in range(3) if p not in places]} for k, places in enumerate(FOLDS)]
    (root / "folds.json").write_text(json.dumps(folds))
    (root / "meta.json").write_text(json.dumps({"dataset": name, "working_size": list(WORKING), "pyramid_levels": 0,
                                                "eval_width": pyramid_size(*WORKING, 0)[0]}))
    layout.masks_of("optflow").mkdir(parents=True)
    for fold in folds:
        m = np.zeros((1, WORKING[1], WORKING[0]), bool)
        m[0, 16:48, 32:96] = True
        masks = {i: m for i in fold["train_ids"]}
        (layout.masks_of("optflow") / f"fold{fold['index']}.json").write_text(
            json.dumps(to_coco(masks, {i: i for i in masks})))
    return PooledSource(name, layout, Rectified.open(root))


@pytest.fixture
def three(tmp_path):
    """Two sources (a, b) and the target (t), each with distinguishable images."""
    return {n: world(tmp_path, n, v) for n, v in (("a", 0), ("b", 80), ("t", 160))}


def test_the_sources_are_every_candidate_but_the_target():
    assert pooled_sources("planetarium", ["synthetic", "planetarium", "stromovka"]) == ["synthetic", "stromovka"]
    assert pooled_sources("synthetic", ["synthetic", "planetarium", "synthetic"]) == ["planetarium"]
    assert pooled_sources("rosbag", ["synthetic"]) == ["synthetic"]


def test_pooled_samples_come_only_from_the_sources_masks(three):
    """Every fold's masked images of each source, each image once; the target's images never."""
    names = pooled_sources("t", list(three))
    samples, counts = pooled_samples([three[n] for n in names], "optflow")
    assert names == ["a", "b"]
    assert counts == {"a": 6, "b": 6}  # places 0, 1 (fold 0) and 1, 2 (fold 1): all six images, place 1 once
    backgrounds = sorted(int(image[:16].min()) // 80 * 80 for image, _ in samples)  # above the landmark
    assert backgrounds == [0] * 6 + [80] * 6  # never 160, the target's
    assert all(masks.shape == (1, WORKING[1], WORKING[0]) and masks.any() for _, masks in samples)


def test_the_digest_follows_the_sources_mask_files_and_the_settings(three, tmp_path):
    sources = [three["a"], three["b"]]
    base = pooled_digest(sources, "optflow", settings(tmp_path))
    mask_file = three["b"].layout.masks_of("optflow") / "fold1.json"
    mask_file.write_bytes(mask_file.read_bytes())  # rewritten, same bytes
    assert pooled_digest(sources, "optflow", settings(tmp_path)) == base
    (three["t"].layout.masks_of("optflow") / "fold0.json").write_text("{}")  # the target is no input
    assert pooled_digest(sources, "optflow", settings(tmp_path)) == base
    assert pooled_digest(sources, "optflow", settings(tmp_path, epochs=2)) != base
    assert pooled_digest(sources[:1], "optflow", settings(tmp_path)) != base
    mask_file.write_bytes(mask_file.read_bytes() + b" ")
    assert pooled_digest(sources, "optflow", settings(tmp_path)) != base


def test_with_an_imagenet_start_the_stage_writes_only_the_marker(tmp_path):
    run = run_stage_inprocess("pretrain", tmp_path, "+method=optflow")
    folder = tmp_path / "pooled" / "synthetic" / "seeds" / "0" / "models" / "optflow"
    assert [p.name for p in folder.iterdir()] == ["metrics.json"]
    assert json.loads((folder / "metrics.json").read_text()) == {"start": "imagenet", "note": IMAGENET_MARKER}
    assert recorded_digest(folder, "metrics.json") is None
    assert "no pooled model" in run.stdout


def test_one_run_writes_the_start_of_every_dataset_method_and_seed_unless_the_command_names_one(tmp_path):
    """DVC runs pretrain once for the whole sweep (one process on every `dvc repro`, not one per triple); a command
    that names its dataset and seed writes that one only."""
    sweep = ("pipeline.datasets=[synthetic,planetarium]", "pipeline.methods=[optflow,temporal]", "pipeline.seeds=[0,2]")
    run_stage("pretrain", tmp_path, *sweep, world=[])
    written = sorted(p.relative_to(tmp_path / "pooled").parent.as_posix()
                     for p in (tmp_path / "pooled").rglob("metrics.json"))
    assert written == [f"{d}/seeds/{s}/models/{m}" for d in ("planetarium", "synthetic") for s in (0, 2)
                       for m in ("optflow", "temporal")]
    named = tmp_path / "named"
    run_stage("pretrain", named, *sweep, "dataset=synthetic", "seed=2", "+method=temporal", world=[])
    assert [p.relative_to(named / "pooled").parent.as_posix() for p in (named / "pooled").rglob("metrics.json")] \
        == ["synthetic/seeds/2/models/temporal"]


def test_a_missing_source_stops_the_stage_with_one_line_naming_it(tmp_path):
    run = run_stage_inprocess("pretrain", tmp_path, "+method=optflow", "train.start=pooled", check=False)
    missing = tmp_path / "planetarium" / "rectified"
    assert run.returncode == 2 and "\n" not in run.error and "Traceback" not in run.stderr
    assert str(missing) in run.error and "python -m stages.rectify dataset=planetarium" in run.error
    world(tmp_path, "planetarium", 30)
    masks = tmp_path / "planetarium" / "masks" / "optflow"
    for f in masks.iterdir():
        f.unlink()
    run = run_stage_inprocess("pretrain", tmp_path, "+method=optflow", "train.start=pooled",
                              "train.pooled_sources=[synthetic,planetarium]", check=False)
    assert run.returncode == 2 and "\n" not in run.error
    assert str(masks / "fold0.json") in run.error
    assert f"python -m stages.generate_masks dataset=planetarium pipeline.results={tmp_path} +method=optflow` first" \
        in run.error


class _Stop(Exception):
    pass


def test_train_fold_with_a_pooled_start_starts_from_the_pooled_weights(three, tmp_path, monkeypatch):
    target = three["t"]
    folder = target.layout.pooled_model_of("optflow")
    out = tmp_path / "out"
    out.mkdir()
    pooled_settings = settings(tmp_path, start="pooled")
    with pytest.raises(TrainingFailed, match=f"{folder / POOLED_WEIGHTS}: no pooled model.*stages.pretrain"):
        train_fold(target.layout, target.rect, "optflow", 0, SPEC, pooled_settings, out)
    pooled = build_detector(DetectorSpec(SPEC.builder, None, 123)).state_dict()  # another seed: other weights
    save_torch(folder / POOLED_WEIGHTS, pooled)
    (folder / "metrics.json").write_text(json.dumps({"digest": "d1"}))
    seen = {}

    def spy(model, *args, **kwargs):
        seen["state"] = {k: v.clone() for k, v in model.state_dict().items()}
        raise _Stop

    monkeypatch.setattr(train_folds, "fit", spy)
    with pytest.raises(_Stop):
        train_fold(target.layout, target.rect, "optflow", 0, SPEC, pooled_settings, out)
    fresh = build_detector(SPEC).state_dict()
    name = "roi_heads.box_predictor.cls_score.weight"
    assert not torch.equal(fresh[name], pooled[name])
    assert all(torch.equal(seen["state"][k], pooled[k]) for k in pooled)
    with pytest.raises(_Stop):  # the imagenet start keeps the freshly built model
        train_fold(target.layout, target.rect, "optflow", 0, SPEC, settings(tmp_path), out)
    assert torch.equal(seen["state"][name], fresh[name])


@pytest.mark.slow
def test_a_pooled_model_is_trained_recorded_and_fine_tuned_from(three, tmp_path):
    target, sources = three["t"], [three["a"], three["b"]]
    folder = target.layout.pooled_model_of("optflow")
    metrics = train_pooled("t", sources, "optflow", SPEC, settings(tmp_path), folder, "metrics.json")
    assert metrics["sources"] == ["a", "b"] and metrics["n_images"] == {"a": 6, "b": 6}
    assert recorded_digest(folder, "metrics.json") == pooled_digest(sources, "optflow", settings(tmp_path))
    assert (folder / POOLED_WEIGHTS).is_file()
    with pytest.raises(TrainingFailed, match="among its own sources"):
        train_pooled("a", sources, "optflow", SPEC, settings(tmp_path), folder, "metrics.json")
    results = train_folds.train_method(target.layout, target.rect, "optflow", SPEC, settings(tmp_path, start="pooled",
                                                                                        val_fraction=0.5))
    assert {r["start"] for r in results.values()} == {"pooled"}


def test_the_stage_retrains_only_when_the_digest_changes(tmp_path, monkeypatch):
    """With start=pooled the stage trains when the pooled folder holds no model of the same inputs, else nothing;
    the target (the tiny run's synthetic) is never a source. Training itself is replaced by a spy that writes a
    model recording the digest, as train_pooled does."""
    import landmarks.detect.pooled

    for name, value in (("planetarium", 0), ("stromovka", 80)):
        world(tmp_path, name, value)
    calls = []

    def spy(target, sources, method, detector, settings, folder, metrics_name):
        calls.append((target, [s.name for s in sources]))
        folder.mkdir(parents=True, exist_ok=True)
        save_torch(folder / POOLED_WEIGHTS, {})
        metrics = {"n_images": {}, "n_train": 0, "n_val": 0, "model_epoch": 0, "final": {},
                   "digest": pooled_digest(sources, method, settings)}
        (folder / metrics_name).write_text(json.dumps(metrics))
        return metrics

    monkeypatch.setattr(landmarks.detect.pooled, "train_pooled", spy)  # the stage imports it when it trains
    pooled = ("+method=optflow", "train.start=pooled")
    run_stage_inprocess("pretrain", tmp_path, *pooled)
    assert calls == [("synthetic", ["planetarium", "stromovka"])]
    assert "up to date" in run_stage_inprocess("pretrain", tmp_path, *pooled).stdout
    assert len(calls) == 1
    mask_file = tmp_path / "stromovka" / "masks" / "optflow" / "fold0.json"
    mask_file.write_bytes(mask_file.read_bytes() + b"\n")
    run_stage_inprocess("pretrain", tmp_path, *pooled)
    assert len(calls) == 2
    run_stage_inprocess("pretrain", tmp_path, *pooled, "train.epochs=2")  # other settings: another model
    assert len(calls) == 3
