"""Inference filters, RLE, mAP, preprocessing and the train/val split, on constructed arrays."""

import json

import numpy as np
import pytest
import torch
from torchvision.ops import box_iou

from landmarks.data.rectify import pyramid_down, pyramid_size
from landmarks.detect.infer import detect, filter_detections, predict
from landmarks.detect.metrics import METRIC_NAMES, mean_average_precision
from landmarks.detect.model import build_model
from landmarks.detect.precision import mixed_precision, native_bfloat16, resolve_precision
from landmarks.detect.preprocess import downsample_masks, preprocess_sample
from landmarks.detect.train import split_train_val
from landmarks.types import rle
from landmarks.types.detections import Detections


def _mask(h, w, y0, y1, x0, x1):
    m = np.zeros((h, w), bool)
    m[y0:y1, x0:x1] = True
    return m


def test_filter_keeps_confident_small_non_empty_detections():
    h, w = 30, 60  # 1800 pixels; a third is 600
    masks = np.stack([
        _mask(h, w, 0, 10, 0, 10),  # 100 px, score 0.9: kept
        _mask(h, w, 0, 10, 0, 10),  # score 0.49: dropped (below 0.5)
        _mask(h, w, 0, 10, 0, 60),  # 600 px = exactly a third, score 0.5: kept
        _mask(h, w, 0, 11, 0, 60),  # 660 px > a third: dropped
        np.zeros((h, w), bool),     # empty mask: dropped
    ])
    det = Detections(np.array([0.9, 0.49, 0.5, 0.95, 0.8]), np.zeros((5, 4)), masks)
    kept = filter_detections(det, min_score=0.5, max_area_fraction=1 / 3)
    assert kept.scores.tolist() == pytest.approx([0.9, 0.5])
    assert kept.image_shape == (h, w)
    loose = filter_detections(det, min_score=0.4, max_area_fraction=0.5)
    assert loose.scores.tolist() == pytest.approx([0.9, 0.49, 0.5, 0.95])
    assert len(filter_detections(Detections.empty(h, w), min_score=0.5, max_area_fraction=1 / 3)) == 0


def test_predict_and_detect_shapes_and_mode_restored():
    torch.manual_seed(0)
    model = build_model(min_size=64, max_size=128).train()
    images = [np.random.default_rng(i).integers(0, 255, (64, 128, 3), dtype=np.uint8) for i in range(3)]
    raw = predict(model, images, batch_size=2, precision="float32")
    assert model.training and len(raw) == 3
    assert all(d.image_shape == (64, 128) for d in raw)
    # detect() thresholds before the mask head; the result equals filtering the raw detections. The random
    # model's scores are all close to 0.5: take a threshold halfway between two of them.
    scores = np.unique(np.concatenate([d.scores for d in raw]))
    i = int(np.argmax(np.diff(scores[len(scores) // 4 : 3 * len(scores) // 4]))) + len(scores) // 4
    min_score = float(scores[i] + scores[i + 1]) / 2
    filtered = detect(model, images, min_score=min_score, max_area_fraction=1.0, batch_size=2, mask_threshold=0.5,
                      precision="float32")
    assert 0 < sum(map(len, filtered)) < sum(map(len, raw))
    for r, f in zip(raw, filtered):
        expected = filter_detections(r, min_score=min_score, max_area_fraction=1.0)
        np.testing.assert_allclose(f.scores, expected.scores, rtol=1e-5)
        np.testing.assert_array_equal(f.masks, expected.masks)
    assert model.roi_heads.score_thresh == 0.05
    # Working-resolution images: detections at the evaluation size, ``levels`` pyramid steps down.
    big = [np.zeros((128, 256, 3), np.uint8)]
    assert detect(model, big, levels=1, min_score=0.5, max_area_fraction=1 / 3, mask_threshold=0.5, precision="float32")[0].image_shape == (64, 128)
    assert detect(model, big, levels=2, min_score=0.5, max_area_fraction=1 / 3, mask_threshold=0.5, precision="float32")[0].image_shape == (32, 64)


def test_rle_round_trip_and_json():
    rng = np.random.default_rng(0)
    masks = rng.random((3, 17, 23)) > 0.6
    rles = rle.encode(masks)
    assert all(isinstance(r["counts"], str) and r["size"] == [17, 23] for r in rles)
    np.testing.assert_array_equal(rle.decode(json.loads(json.dumps(rles))), masks)
    assert rle.encode(np.zeros((0, 5, 6), bool)) == []
    assert rle.decode([], (5, 6)).shape == (0, 5, 6)
    det = Detections.from_masks(masks, scores=np.array([0.3, 0.2, 0.9]))
    back = rle.detections_from_dict(json.loads(json.dumps(rle.detections_to_dict(det))))
    np.testing.assert_array_equal(back.masks, det.masks)
    np.testing.assert_allclose(back.boxes, det.boxes)
    np.testing.assert_allclose(back.scores, det.scores)
    assert rle.detections_from_dict(rle.detections_to_dict(Detections.empty(4, 7))).image_shape == (4, 7)


def test_map_perfect_half_and_empty():
    gt = np.stack([_mask(40, 80, 5, 20, 5, 30), _mask(40, 80, 20, 35, 40, 70)])
    perfect = Detections.from_masks(gt, scores=np.array([0.9, 0.8]))
    result = mean_average_precision([perfect, Detections.empty(40, 80)], [gt, np.zeros((0, 40, 80), bool)])
    assert set(result) == set(METRIC_NAMES)
    assert all(v == pytest.approx(1.0) for v in result.values())
    # Only one of the two found: AP (all-point interpolated, as COCO) is 0.5.
    half = Detections.from_masks(gt[:1], scores=np.array([0.9]))
    assert mean_average_precision([half], [gt])["segm_map_50"] == pytest.approx(0.5, abs=0.01)
    # No ground truth anywhere: undefined, -1 by COCO's convention.
    assert mean_average_precision([Detections.empty(4, 4)], [np.zeros((0, 4, 4), bool)])["bbox_map"] == -1


def test_preprocessing_halves_images_and_masks_by_area():
    image = np.zeros((40, 81, 3), np.uint8)
    assert pyramid_down(image, 1).shape == (20, 41, 3)
    masks = np.zeros((3, 40, 80), bool)
    masks[0, 0:4, 0:4] = True          # a 2x2 block of output pixels
    masks[1, 0:4, 0:1] = True          # one column: a quarter of each output pixel, vanishes
    masks[2, 10:11, 10:12] = True      # half of one output pixel: not more than half, vanishes
    small = downsample_masks(masks, (20, 40))
    assert small[0].sum() == 4 and small[1].sum() == 0 and small[2].sum() == 0
    img, kept = preprocess_sample(np.zeros((40, 80, 3), np.uint8), masks, 1)
    assert img.shape == (20, 40, 3) and kept.shape == (1, 20, 40)


@pytest.mark.parametrize("levels", [0, 1, 2, 3])
def test_one_pyramid_for_images_training_samples_and_sizes(levels):
    """Training samples, detector inputs and the evaluation size all come from ``landmarks.data.rectify``."""
    image = np.random.default_rng(0).integers(0, 255, (45, 83, 3), dtype=np.uint8)
    masks = np.zeros((1, 45, 83), bool)
    masks[0, :24, :40] = True
    small = pyramid_down(image, levels)
    assert small.shape[1::-1] == pyramid_size(83, 45, levels)
    img, kept = preprocess_sample(image, masks, levels)
    np.testing.assert_array_equal(img, small)
    assert kept.shape == (1, *small.shape[:2])
    with pytest.raises(ValueError, match="H x W x 3 uint8"):
        pyramid_down(image.astype(np.float32), levels)
    with pytest.raises(ValueError, match="integer >= 0"):
        pyramid_down(image, -1)


def test_split_train_val_is_a_seeded_partition():
    train, val = split_train_val(50, 0.1, seed=3)
    assert len(val) == 5 and len(train) == 45
    assert sorted(np.concatenate([train, val]).tolist()) == list(range(50))
    assert np.array_equal(val, split_train_val(50, 0.1, seed=3)[1])
    assert not np.array_equal(val, split_train_val(50, 0.1, seed=4)[1])
    assert len(split_train_val(5, 0.1)[1]) == 1


def test_precision_choice_and_bfloat16_detections_come_back_as_float32():
    assert resolve_precision("float32") == "float32" and resolve_precision("bfloat16") == "bfloat16"
    assert resolve_precision("auto") == ("bfloat16" if native_bfloat16(torch.device("cpu")) else "float32")
    with pytest.raises(ValueError, match="unknown precision 'fp16'"):
        resolve_precision("fp16")
    torch.manual_seed(0)
    model = build_model(min_size=64, max_size=128, box_score_thresh=0.0)
    image = np.random.default_rng(0).integers(0, 255, (64, 128, 3), dtype=np.uint8)
    (full,) = predict(model, [image], precision="float32")
    (half,) = predict(model, [image], precision="bfloat16")
    assert len(half) > 0 and half.scores.dtype == np.float32 and half.boxes.dtype == np.float32
    # bfloat16 keeps 8 bits of mantissa: its best box is one of float32's, to rounding
    assert abs(half.scores.max() - full.scores.max()) < 0.05
    best = torch.from_numpy(half.boxes[half.scores.argmax()][None])
    assert float(box_iou(best, torch.from_numpy(full.boxes)).max()) > 0.8


def test_mixed_precision_wraps_the_dense_parts_only_inside_the_block():
    torch.manual_seed(0)
    model = build_model(min_size=64, max_size=128).eval()
    x = torch.rand(1, 3, 64, 128)
    with mixed_precision(model, "bfloat16"):
        with mixed_precision(model, "bfloat16"):  # nested, as fit's validation inside its training block
            pass
        features = model.backbone(x)  # still wrapped after the inner block
        assert all(f.dtype == torch.float32 for f in features.values())  # bfloat16 inside, float32 out
        assert set(model.state_dict()) == set(build_model(min_size=64, max_size=128).state_dict())
    assert all("forward" not in m.__dict__ for m in model.modules())  # restored
    with torch.no_grad():
        full = model.backbone(x)["0"]
    assert not torch.equal(full, features["0"]) and torch.allclose(full, features["0"], atol=0.1, rtol=0.05)
