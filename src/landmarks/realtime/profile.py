"""Inference-time speed levers for a trained torchvision Mask R-CNN."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch
from torchvision.models.detection import MaskRCNN

from landmarks.detect.infer import filter_detections, to_detections, to_tensor
from landmarks.detect.precision import mixed_precision, resolve_precision
from landmarks.types.detections import Detections


@dataclass(frozen=True)
class SpeedProfile:
    """How to run a trained detector on a CPU. ``None`` keeps the model's own setting.

    rpn_pre_nms_top_n: proposals kept per pyramid level before the RPN's NMS.
    rpn_post_nms_top_n: proposals after it: the box head (two 1024-wide linear layers on 7x7x256 RoI features)
        runs on each, which makes it the largest cost at 320 x 160 with torchvision-like settings.
    detections_per_img: most detections returned; the mask head (about 1 GFLOP per RoI) runs on each one that
        passes the score threshold.
    quantize_linear: int8 dynamic quantisation (``torch.ao.quantization.quantize_dynamic``) of the linear layers
        (the box head); convolutions stay float.
    threads: torch intra-op threads, set process-wide (``torch.set_num_threads``) when the profile is applied;
        None: unchanged.
    input_scale: the network sees the frame rescaled by this factor (torchvision's internal resize, so boxes and
        masks come back at the frame's size); the backbone and FPN cost falls with its square. The detector was
        trained at scale 1: whether its detections hold up at another is for the benchmark to show.
    script: compile the model with TorchScript (``torch.jit.script``), an inference-only export.
    onnx: parts of the detector to run in ONNX Runtime (``onnx_export.onnx_accelerated``: some of ``PARTS``, or
        ``("model",)`` for the whole graph), on ``threads`` threads (or torch's current number); the same
        detections as PyTorch's to float rounding. Empty: PyTorch only. Needs the optional extra ``[onnx]``.
    precision: ``"float32"``, ``"bfloat16"`` (mixed precision: about twice as fast on a CPU with AMX
        or AVX512-BF16) or ``"auto"`` (bfloat16 where native); see ``landmarks.detect.precision``.
    channels_last: convolution weights in channels-last layout (faster oneDNN convolutions, bfloat16 above all).
    """

    name: str = "as trained"
    rpn_pre_nms_top_n: int | None = None
    rpn_post_nms_top_n: int | None = None
    detections_per_img: int | None = None
    quantize_linear: bool = False
    threads: int | None = None
    input_scale: float = 1.0
    script: bool = False
    onnx: tuple[str, ...] = ()
    precision: str = "float32"
    channels_last: bool = False


def apply_profile(model: MaskRCNN, profile: SpeedProfile) -> MaskRCNN:
    """A copy of ``model`` in eval mode with ``profile``'s inference settings; ``model`` is left unchanged.

    Only test-time settings change (torchvision's ``rpn._pre_nms_top_n["testing"]``,
    ``rpn._post_nms_top_n["testing"]``, ``roi_heads.detections_per_img``), plus the optional quantisation.
    """
    fast = copy.deepcopy(model).eval()
    if profile.rpn_pre_nms_top_n is not None:
        fast.rpn._pre_nms_top_n = {**fast.rpn._pre_nms_top_n, "testing": int(profile.rpn_pre_nms_top_n)}
    if profile.rpn_post_nms_top_n is not None:
        fast.rpn._post_nms_top_n = {**fast.rpn._post_nms_top_n, "testing": int(profile.rpn_post_nms_top_n)}
    if profile.detections_per_img is not None:
        fast.roi_heads.detections_per_img = int(profile.detections_per_img)
    if profile.input_scale != 1.0:
        t = fast.transform
        t.min_size = tuple(int(round(m * profile.input_scale)) for m in t.min_size)
        t.max_size = int(round(t.max_size * profile.input_scale))
    if profile.quantize_linear:
        fast = torch.ao.quantization.quantize_dynamic(fast, {torch.nn.Linear}, dtype=torch.qint8)
    if profile.channels_last:
        fast = fast.to(memory_format=torch.channels_last)
    if profile.threads is not None:
        torch.set_num_threads(int(profile.threads))
    return fast


class FastDetector:
    """Filtered detections of single camera frames with a :class:`SpeedProfile`, as ``landmarks.detect.detect``
    gives them (score >= min_score, mask area <= max_area_fraction of the image, non-empty masks).

    Call it with a sequence of H x W x 3 uint8 RGB images at the evaluation resolution. The filters and the
    mask threshold have no defaults: they are conf/infer.yaml's.
    """

    def __init__(self, model: MaskRCNN, profile: SpeedProfile, *, min_score: float, max_area_fraction: float,
                 mask_threshold: float) -> None:
        precision = resolve_precision(profile.precision)
        if profile.onnx and (profile.script or profile.quantize_linear):
            raise ValueError(f"{profile.name}: choose one export (script or onnx); onnx runs float layers only")
        if profile.onnx and precision != "float32":
            raise ValueError(f"{profile.name}: the ONNX Runtime parts run in float32; set precision float32")
        if precision != "float32" and (profile.script or profile.quantize_linear):
            raise ValueError(f"{profile.name}: bfloat16 autocast runs the eager float model only")
        fast = apply_profile(model, profile)
        # torchvision keeps scores strictly above its threshold: boxes under min_score never reach the mask head
        fast.roi_heads.score_thresh = max(fast.roi_heads.score_thresh, math.nextafter(min_score, -math.inf))
        self.profile, self.precision = profile, precision
        self.model = torch.jit.script(fast) if profile.script else fast
        self._exported = not profile.onnx  # the ONNX export happens at the first frame (it traces an image)
        self.min_score, self.max_area_fraction, self.mask_threshold = min_score, max_area_fraction, mask_threshold

    @torch.inference_mode()
    def __call__(self, images: Sequence[np.ndarray]) -> list[Detections]:
        found = []
        for image in images:
            tensor = to_tensor(image)
            if not self._exported:
                from landmarks.realtime.onnx_export import onnx_accelerated  # the optional extra [onnx]

                self.model = onnx_accelerated(self.model, tensor, self.profile.threads, self.profile.onnx)
                self._exported = True
            with mixed_precision(self.model, self.precision):
                output = self.model([tensor])
            output = (output[1] if self.profile.script else output)[0]  # scripted: (losses, detections)
            raw = to_detections(output, image.shape[:2], self.mask_threshold)
            found.append(filter_detections(raw, min_score=self.min_score, max_area_fraction=self.max_area_fraction))
        return found
