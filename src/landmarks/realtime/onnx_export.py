"""The dense layers of a trained torchvision Mask R-CNN run by ONNX Runtime: an inference-only export.

``onnx_accelerated`` exports the parts of the detector that are plain tensor arithmetic (the backbone with its
FPN, the RPN head, the box head, the mask head with its predictor) to ONNX, and returns a copy of the model in
which each chosen part runs in an ONNX Runtime session. Everything between them stays torchvision's own code
(anchors, box decoding, NMS, RoI alignment, pasting the masks into the image), so the control flow is the model's
and the outputs equal PyTorch's to float rounding (``tests/test_realtime.py``). ``"model"`` instead exports the
whole detector as one graph (torchvision's detection models trace to ONNX whole, NMS and mask pasting included).

Why only the dense parts: torchvision's exported whole-model graph merges the RoI pooling levels with a
ScatterElements that costs about as much as the box head, and pastes the masks in an ONNX Loop. Idle ONNX Runtime
threads must not spin here, or they take the cores from the PyTorch operators in between.

What it gives (2 CPU cores, 320 x 160, ``python -m benchmarks.bench_realtime``; the figures: docs/benchmarks.md):
in isolation the backbone + FPN runs faster than in eager PyTorch, but over a whole frame on 2 threads the gain
measured nil, and the whole graph is slower than eager. It is kept as a lever to measure on
other machines, not as a default, and so is an optional extra: ``pip install -e ".[onnx]"`` (``onnx`` and
``onnxruntime``, imported only when an export runs).
"""

from __future__ import annotations

import copy
import importlib.util
import io
import warnings
from collections import OrderedDict

import numpy as np
import torch
from torch import nn
from torchvision.models.detection import MaskRCNN

OPSET = 17


def available() -> bool:
    """Whether the optional extra ``[onnx]`` (onnx, onnxruntime) is installed."""
    try:
        return all(importlib.util.find_spec(name) is not None for name in ("onnx", "onnxruntime"))
    except (ImportError, ValueError):  # a module blocked or half-imported
        return False


def _session(module: nn.Module, examples: tuple, dynamic: dict[int, dict[int, str]], n_outputs: int, threads: int,
             output_axes: dict[int, dict[int, str]] | None = None):
    import onnxruntime  # imported here: the optional extra [onnx], only this export needs it

    inputs = [f"in{i}" for i in range(len(examples))]
    outputs = [f"out{i}" for i in range(n_outputs)]
    axes = {**{inputs[i]: a for i, a in dynamic.items()}, **{outputs[i]: a for i, a in (output_axes or {}).items()}}
    buffer = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # tracer warnings (shapes taken as constants where they are)
        torch.onnx.export(module, examples, buffer, opset_version=OPSET, dynamo=False, input_names=inputs,
                          output_names=outputs, dynamic_axes=axes)
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.log_severity_level = 3  # errors only
    # ONNX Runtime's idle threads spin by default, and would take the cores from PyTorch's ops in between
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return onnxruntime.InferenceSession(buffer.getvalue(), options, providers=["CPUExecutionProvider"])


class _OrtPart(nn.Module):
    """One exported part: tensors in, tensors out through an ONNX Runtime session; ``original`` is the PyTorch
    module it replaces."""

    def __init__(self, session, original: nn.Module | None) -> None:
        super().__init__()
        self.session, self.original = session, original

    def run(self, *tensors: torch.Tensor) -> list[torch.Tensor]:
        feeds = {f"in{i}": np.ascontiguousarray(t.detach().cpu().numpy()) for i, t in enumerate(tensors)}
        return [torch.from_numpy(out) for out in self.session.run(None, feeds)]


class _Backbone(_OrtPart):
    def __init__(self, session, original: nn.Module, names: list[str]) -> None:
        super().__init__(session, original)
        self.names, self.out_channels = names, original.out_channels

    def forward(self, images: torch.Tensor) -> "OrderedDict[str, torch.Tensor]":
        return OrderedDict(zip(self.names, self.run(images)))


class _RpnHead(_OrtPart):
    def forward(self, features: list[torch.Tensor]) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        out = self.run(*features)
        return out[: len(features)], out[len(features) :]


class _RoiPart(_OrtPart):
    """A batch of zero RoIs (no proposal survived) goes to the original PyTorch module, since ONNX Runtime rejects
    some empty inputs."""

    def forward(self, rois: torch.Tensor) -> torch.Tensor:
        return self.original(rois) if len(rois) == 0 else self.run(rois)[0]


class _BackboneOutputs(nn.Module):
    """The backbone's dict of feature maps as a tuple, as ONNX export needs."""

    def __init__(self, backbone: nn.Module) -> None:
        super().__init__()
        self.backbone = backbone

    def forward(self, images: torch.Tensor) -> tuple[torch.Tensor, ...]:
        return tuple(self.backbone(images).values())


class _RpnHeadOutputs(nn.Module):
    """The RPN head on one input per pyramid level; its two lists (logits, box deltas) as one flat tuple."""

    def __init__(self, head: nn.Module) -> None:
        super().__init__()
        self.head = head

    def forward(self, *levels: torch.Tensor) -> tuple[torch.Tensor, ...]:
        logits, deltas = self.head(list(levels))
        return (*logits, *deltas)


PARTS = ("backbone", "rpn_head", "box_head", "mask_head")
OUTPUTS = ("boxes", "labels", "scores", "masks")


class _WholeModel(_OrtPart):
    """The whole detector in one ONNX Runtime session, called as torchvision's model is (a list of images)."""

    def forward(self, images: list[torch.Tensor]) -> list[dict[str, torch.Tensor]]:
        return [dict(zip(OUTPUTS, self.run(image))) for image in images]


def onnx_accelerated(model: MaskRCNN, example: torch.Tensor, threads: int | None = None,
                     parts: tuple[str, ...] = ("backbone", "rpn_head", "mask_head")) -> nn.Module:
    """A copy of ``model`` (eval mode) whose ``parts`` (of ``PARTS``: backbone + FPN, RPN head, box head, mask head
    with its predictor) run in ONNX Runtime on ``threads`` threads (default: torch's current number); or, with
    ``parts=("model",)``, the whole detector as one ONNX graph. Either is called as the model is.
    ``example``: a 3 x H x W float image of the size to expect (the exports accept any height, width and number
    of RoIs). The default leaves the box head to PyTorch, whose matrix product (MKL) was the faster one here."""
    unknown = set(parts) - set(PARTS) - ({"model"} if tuple(parts) == ("model",) else set())
    if unknown or not parts:
        raise ValueError(f"unknown parts {sorted(unknown)}; expected some of {PARTS}, or ('model',)")
    if not available():
        raise ImportError('the ONNX Runtime export needs the optional extra: pip install -e ".[onnx]"')
    fast = copy.deepcopy(model).eval()
    threads = int(threads or torch.get_num_threads())
    if tuple(parts) == ("model",):
        detections = {i: {0: "detections"} for i in range(len(OUTPUTS))}
        return _WholeModel(_session(fast, ([example],), {0: {1: "height", 2: "width"}}, len(OUTPUTS), threads,
                                    detections), None)
    with torch.no_grad():
        images, _ = fast.transform([example])
        features = fast.backbone(images.tensors)
        levels = list(features.values())
        boxes = torch.tensor([[0.0, 0.0, 16.0, 16.0], [8.0, 4.0, 64.0, 40.0]])
        size = images.image_sizes
        box_features = fast.roi_heads.box_roi_pool(features, [boxes], size)
        mask_features = fast.roi_heads.mask_roi_pool(features, [boxes], size)
    rois = {0: {0: "rois"}}
    if "backbone" in parts:
        session = _session(_BackboneOutputs(fast.backbone), (images.tensors,), {0: {2: "height", 3: "width"}},
                           len(levels), threads)
        fast.backbone = _Backbone(session, fast.backbone, list(features))
    if "rpn_head" in parts:
        session = _session(_RpnHeadOutputs(fast.rpn.head), tuple(levels),
                           {i: {2: f"height{i}", 3: f"width{i}"} for i in range(len(levels))}, 2 * len(levels),
                           threads)
        fast.rpn.head = _RpnHead(session, fast.rpn.head)
    if "box_head" in parts:
        fast.roi_heads.box_head = _RoiPart(_session(fast.roi_heads.box_head, (box_features,), rois, 1, threads),
                                           fast.roi_heads.box_head)
    if "mask_head" in parts:
        mask_net = nn.Sequential(fast.roi_heads.mask_head, fast.roi_heads.mask_predictor).eval()
        # roi_heads calls mask_head then mask_predictor: the exported pair goes first, the identity second
        fast.roi_heads.mask_head = _RoiPart(_session(mask_net, (mask_features,), rois, 1, threads), mask_net)
        fast.roi_heads.mask_predictor = nn.Identity()
    return fast
