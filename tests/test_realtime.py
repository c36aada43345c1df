"""The robot's runtime (landmarks.realtime): speed profiles change only inference settings, the fast detector
agrees with the pipeline's detector, and a teach map aligns frames with the time split into network and matching."""

from __future__ import annotations

import numpy as np
import torch

from landmarks.align.position import PositionAligner
from landmarks.align.sift import SiftAligner
from landmarks.detect.detections import Detections
from landmarks.detect.infer import detect
from landmarks.detect.model import build_model
from landmarks.realtime import FastDetector, SpeedProfile, TeachMap, apply_profile


def small_model():
    torch.manual_seed(0)
    model = build_model("mobilenet_v2_fpn", 2, min_size=80, max_size=160).eval()
    model.roi_heads.score_thresh = 0.0
    return model


def test_profile_changes_inference_settings_on_a_copy():
    model = small_model()
    fast = apply_profile(model, SpeedProfile("p", rpn_pre_nms_top_n=50, rpn_post_nms_top_n=20,
                                             detections_per_img=5, input_scale=0.5))
    assert fast.rpn._pre_nms_top_n["testing"] == 50 and fast.rpn._post_nms_top_n["testing"] == 20
    assert fast.roi_heads.detections_per_img == 5 and fast.transform.min_size == (40,) and fast.transform.max_size == 80
    assert model.rpn._post_nms_top_n["testing"] == 200 and model.transform.min_size == (80,)  # original unchanged
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), fast.state_dict().values()))


def test_fast_detector_as_trained_equals_the_pipeline_detector():
    model = small_model()
    image = np.random.default_rng(0).integers(0, 255, (80, 160, 3), dtype=np.uint8)
    want = detect(model, [image], min_score=0.0, max_area_fraction=1.0)[0]
    got = FastDetector(model, SpeedProfile(), min_score=0.0, max_area_fraction=1.0)([image])[0]
    assert len(got) == len(want) > 0
    assert np.allclose(got.scores, want.scores) and np.array_equal(got.masks, want.masks)


def test_teach_map_aligns_with_map_detections_from_teach_time():
    rng = np.random.default_rng(1)
    scene = rng.integers(0, 255, (80, 200, 3), dtype=np.uint8)
    map_img, query = scene[:, 20:180], scene[:, 14:174]  # content moves +6 px in the query
    masks = np.zeros((2, 80, 160), bool)
    masks[0, 10:30, 30:50], masks[1, 40:60, 100:120] = True, True
    map_det = Detections(np.ones(2), np.zeros((2, 4)), masks)
    query_det = Detections(np.ones(2), np.zeros((2, 4)), np.roll(masks, 6, axis=2))
    calls = []
    teach = TeachMap.record({"m": map_img}, lambda imgs: calls.append(len(imgs)) or [map_det] * len(imgs))
    result, timing = teach.align("m", query, lambda imgs: [query_det] * len(imgs), PositionAligner())
    assert calls == [1] and result.ok and result.shift_px == 6
    assert timing.detect_s >= 0 and timing.match_s >= 0 and timing.total_s == timing.detect_s + timing.match_s
    sift_result, sift_timing = teach.align("m", query, None, SiftAligner())  # no detections needed
    assert abs(sift_result.shift_px - 6) < 1 and sift_timing.detect_s < 1e-3
