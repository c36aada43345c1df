"""The robot's runtime (landmarks.realtime): speed profiles change only inference settings, the fast detector
agrees with the pipeline's detector, and a teach map aligns frames with the time split into network and matching."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch
from confs import component
from threadpoolctl import threadpool_info

from landmarks.align.base import repeat, teach
from landmarks.align.position import PositionAligner
from landmarks.detect.infer import detect
from landmarks.detect.model import build_model
from landmarks.realtime import (
    FastDetector,
    RouteMap,
    SpeedProfile,
    align_in_flight,
    apply_profile,
    onnx_export,
    repeat_in_flight,
)
from landmarks.types.detections import Detections

# Pixel parameters at 320 wide (conf/rectify.yaml's reference width) for these 160 px images; SIFT as conf sets it.
POSITION, SIFT = PositionAligner(reference_width=320), component("aligner", "sift")
FILTERS = dict(min_score=0.5, max_area_fraction=1 / 3, mask_threshold=0.5)  # the detector's filters (conf/infer.yaml's in the stages)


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
    want = detect(model, [image], min_score=0.0, max_area_fraction=1.0, mask_threshold=0.5, precision="float32")[0]
    got = FastDetector(model, SpeedProfile(), min_score=0.0, max_area_fraction=1.0, mask_threshold=0.5)([image])[0]
    assert len(got) == len(want) > 0
    assert np.allclose(got.scores, want.scores) and np.array_equal(got.masks, want.masks)


def test_fast_detector_in_bfloat16_equals_the_pipeline_detector_in_bfloat16():
    model = small_model()
    image = np.random.default_rng(0).integers(0, 255, (80, 160, 3), dtype=np.uint8)
    want = detect(model, [image], min_score=0.0, max_area_fraction=1.0, mask_threshold=0.5, precision="bfloat16")[0]
    profile = SpeedProfile("bf16", precision="bfloat16", channels_last=True)
    got = FastDetector(model, profile, min_score=0.0, max_area_fraction=1.0, mask_threshold=0.5)([image])[0]
    assert len(got) == len(want) > 0
    assert np.allclose(got.scores, want.scores, atol=1e-2) and (got.masks != want.masks).mean() < 1e-2
    with pytest.raises(ValueError, match="float32"):
        FastDetector(model, SpeedProfile("onnx bf16", onnx=("backbone",), precision="bfloat16"), **FILTERS)


# The ONNX Runtime export is the optional extra [onnx] (pyproject.toml): its tests need it.
needs_onnx = pytest.mark.skipif(not onnx_export.available(), reason="optional extra [onnx] not installed")
ONNX_CHOICES = [("model",), ("backbone", "rpn_head", "mask_head"), ("backbone", "rpn_head", "box_head", "mask_head")]


@pytest.mark.slow  # seconds each on 2 cores: CI, not the fast lane
@needs_onnx
@pytest.mark.parametrize("parts", ONNX_CHOICES)
def test_onnx_runtime_gives_the_pipeline_detections(parts):
    model = small_model()
    images = [np.random.default_rng(i).integers(0, 255, (80, 160, 3), dtype=np.uint8) for i in range(2)]
    fast = FastDetector(model, SpeedProfile("onnx", onnx=parts, threads=1), min_score=0.0, max_area_fraction=1.0,
                         mask_threshold=0.5)
    for image in images:  # the second image is not the one the export traced
        want = detect(model, [image], min_score=0.0, max_area_fraction=1.0, mask_threshold=0.5, precision="float32")[0]
        got = fast([image])[0]
        assert len(got) == len(want) > 0
        assert np.allclose(got.scores, want.scores, atol=1e-5) and np.allclose(got.boxes, want.boxes, atol=1e-3)
        assert (got.masks != want.masks).mean() < 1e-3  # a pixel at probability 0.5 may round either way
    assert all(type(m).__module__ != "landmarks.realtime.onnx_export" for m in model.modules())  # model untouched


@pytest.mark.slow  # seconds each on 2 cores: CI, not the fast lane
@needs_onnx
@pytest.mark.parametrize("parts", ONNX_CHOICES)
def test_onnx_runtime_without_any_detection(parts):
    # nothing scores 1.0: no RoI reaches the mask head, which ONNX Runtime would reject as an empty batch
    fast = FastDetector(small_model(), SpeedProfile("onnx", onnx=parts, threads=1), min_score=1.0,
                        max_area_fraction=1 / 3, mask_threshold=0.5)
    (found,) = fast([np.zeros((80, 160, 3), np.uint8)])
    assert len(found) == 0 and found.image_shape == (80, 160)


def test_onnx_export_excludes_the_torch_only_levers():
    with pytest.raises(ValueError, match="choose one export"):
        FastDetector(small_model(), SpeedProfile("both", onnx=("backbone",), script=True), **FILTERS)
    with pytest.raises(ValueError, match="unknown parts"):
        FastDetector(small_model(), SpeedProfile("typo", onnx=("backbon",)), **FILTERS)([np.zeros((80, 160, 3), np.uint8)])


def test_teach_map_aligns_with_map_detections_from_teach_time():
    rng = np.random.default_rng(1)
    scene = rng.integers(0, 255, (80, 200, 3), dtype=np.uint8)
    map_img, query = scene[:, 20:180], scene[:, 14:174]  # content moves +6 px in the query
    masks = np.zeros((2, 80, 160), bool)
    masks[0, 10:30, 30:50], masks[1, 40:60, 100:120] = True, True
    map_det = Detections(np.ones(2), np.zeros((2, 4)), masks)
    query_det = Detections(np.ones(2), np.zeros((2, 4)), np.roll(masks, 6, axis=2))
    calls = []
    teach = RouteMap.record({"m": map_img}, lambda imgs: calls.append(len(imgs)) or [map_det] * len(imgs))
    result, timing = teach.align("m", query, lambda imgs: [query_det] * len(imgs), POSITION)
    assert calls == [1] and result.ok and result.shift_px == 6
    assert timing.detect_s >= 0 and timing.match_s >= 0 and timing.total_s == timing.detect_s + timing.match_s
    sift_result, sift_timing = teach.align("m", query, None, SIFT)  # no detections needed
    assert abs(sift_result.shift_px - 6) < 1 and sift_timing.detect_s < 1e-3


def test_frames_in_flight_give_the_serial_results_in_order():
    rng = np.random.default_rng(2)
    scene = rng.integers(0, 255, (80, 260, 3), dtype=np.uint8)
    masks = np.zeros((1, 80, 160), bool)
    masks[0, 20:50, 40:70] = True
    shifts = [-9, -3, 0, 4, 11, 7]

    def detector_for(shift):
        return Detections(np.ones(1), np.zeros((1, 4)), np.roll(masks, shift, axis=2))

    frames = [("m", scene[:, 50 - s : 210 - s]) for s in shifts]  # content moves +s px in frame i
    by_frame = {id(img): detector_for(s) for (_, img), s in zip(frames, shifts)}
    in_use = []

    def make_detector(name):
        def detect_frames(imgs):
            assert name not in in_use  # never lent to two frames at once
            in_use.append(name)
            try:
                return [by_frame[id(img)] for img in imgs]
            finally:
                in_use.remove(name)
        return detect_frames

    teach = RouteMap({"m": scene[:, 50:210]}, {"m": Detections(np.ones(1), np.zeros((1, 4)), masks)})
    serial = [teach.align(key, img, make_detector("s"), POSITION)[0].shift_px for key, img in frames]
    run = align_in_flight(teach, frames, [make_detector("a"), make_detector("b")], POSITION)
    assert [r.shift_px for r, _ in run.results] == serial == shifts
    assert run.wall_s > 0 and run.frames_per_s > 0 and run.latency_s >= 0
    with pytest.raises(ValueError, match="at least one detector"):
        align_in_flight(teach, frames, [], POSITION)


def test_sift_frames_in_flight_give_the_serial_results_in_order_on_one_thread_each():
    rng = np.random.default_rng(3)
    scene = cv2.GaussianBlur(rng.integers(0, 255, (120, 400, 3), dtype=np.uint8), (5, 5), 1.5)
    shifts = [-14, -5, 0, 3, 9, 17, -8, 12]
    frames = [(i % 2, scene[:, 60 + 20 * (i % 2) - s : 380 + 20 * (i % 2) - s]) for i, s in enumerate(shifts)]
    maps = {k: scene[:, 60 + 20 * k : 380 + 20 * k] for k in (0, 1)}
    taught = {k: teach(SIFT, img, None) for k, img in maps.items()}
    serial = [repeat(SIFT, taught[k], img, None) for k, img in frames]
    assert all(r.ok and abs(r.shift_px - s) < 1 for r, s in zip(serial, shifts))

    seen = []

    class Recording:  # SIFT's per-frame side, noting the threads it runs on
        uses_detections = False

        def repeat(self, taught_map, query_img, query_det):
            blas = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
            seen.append((cv2.getNumThreads(), blas))
            return SIFT.repeat(taught_map, query_img, query_det)

    opencv_before = cv2.getNumThreads()
    run = repeat_in_flight(Recording(), taught, frames, workers=2)
    assert [r for r, _ in run.results] == serial  # the same alignments, in input order
    assert len(seen) == len(frames) and all(opencv == 1 and set(blas) == {1} for opencv, blas in seen)
    assert cv2.getNumThreads() == opencv_before  # restored
    assert all(t.detect_s == 0 and t.match_s > 0 for _, t in run.results) and run.frames_per_s > 0
    with pytest.raises(ValueError, match="workers must be >= 1"):
        repeat_in_flight(SIFT, taught, frames, workers=0)
    with pytest.raises(ValueError, match="needs detections"):
        repeat_in_flight(POSITION, taught, frames)
