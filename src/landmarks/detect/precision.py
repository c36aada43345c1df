"""Numeric precision of the detector's layers: float32, or bfloat16 mixed precision (``torch.autocast``).

Under bfloat16 mixed precision (``mixed_precision``) the detector's dense parts (``MIXED_PARTS``: backbone and
FPN, RPN head, box head, mask head) run under autocast, so their convolutions and linear layers compute in
bfloat16, and hand float32 outputs on. Everything between them stays float32: anchors, box decoding and
encoding, NMS, RoI pooling, the losses, and the weights themselves. (Autocast over the whole model would decode
proposals in bfloat16, whose 8-bit mantissa rounds coordinates near 320 px to 2 px: degenerate boxes, and a
NaN box loss within a few dozen training steps.) On a CPU with native bfloat16
matrix units (Intel AMX or AVX512-BF16, used by oneDNN) this cuts the detector's inference time and a
training step (docs/precision.md, ``python -m benchmarks.bench_detector``); on a CPU without them bfloat16 is
emulated and slower, so ``"auto"`` picks it only where it is native. Results differ from float32 by rounding:
the trained detectors and their scores are those of the precision the run used.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch
from torch import nn

PRECISIONS = ("float32", "bfloat16", "auto")
# torchvision MaskRCNN submodules that compute in bfloat16 under mixed precision (those present are used)
MIXED_PARTS = ("backbone", "rpn.head", "roi_heads.box_head", "roi_heads.mask_head", "roi_heads.mask_predictor")


def native_bfloat16(device: torch.device) -> bool:
    """Whether ``device`` runs bfloat16 matrix products natively (AMX / AVX512-BF16 CPUs, bf16-capable GPUs)."""
    if device.type == "cuda":
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported()
    if device.type == "cpu":
        checks = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")  # torch.cpu's capability probes
        return any(getattr(torch.cpu, name, lambda: False)() for name in checks)
    return False


def compute_kernels(device: torch.device | str = "cpu") -> str:
    """What ran the arithmetic, in words for a report: the CPU's vector kernels (torch's capability: AVX2, AVX512,
    ...) and whether its bfloat16 is native (AMX, AVX512-BF16) or emulated; a GPU by its name."""
    device = torch.device(device)
    if device.type == "cuda":
        return f"GPU {torch.cuda.get_device_name(device)}" if torch.cuda.is_available() else "GPU (unavailable)"
    capability = torch.backends.cpu.get_cpu_capability()
    probes = (("_is_amx_tile_supported", "AMX"), ("_is_avx512_bf16_supported", "AVX512-BF16"))
    native = [label for probe, label in probes if getattr(torch.cpu, probe, lambda: False)()]
    return f"CPU {capability}, bfloat16 " + (f"native ({', '.join(native)})" if native else "emulated")


def resolve_precision(precision: str, device: torch.device | str = "cpu") -> str:
    """``"float32"`` or ``"bfloat16"``; ``"auto"`` is bfloat16 where ``device`` has it natively, else float32."""
    if precision not in PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}; expected one of {PRECISIONS}")
    if precision == "auto":
        return "bfloat16" if native_bfloat16(torch.device(device)) else "float32"
    return precision


@contextmanager
def mixed_precision(model: nn.Module, precision: str, device: torch.device | str = "cpu") -> Iterator[nn.Module]:
    """Within the block, ``model``'s ``MIXED_PARTS`` compute under bfloat16 autocast on ``device`` and return
    float32 tensors, when ``precision`` resolves to bfloat16; otherwise nothing changes. The model's structure
    and state dict are untouched (only the parts' ``forward`` is wrapped, and restored on exit); nesting is safe.
    """
    device = torch.device(device)
    if resolve_precision(precision, device) != "bfloat16":
        yield model
        return
    names = dict(model.named_modules())
    parts = [names[n] for n in MIXED_PARTS if n in names]
    saved = [part.__dict__.get("forward") for part in parts]  # an outer block's wrapper, if nested
    for part in parts:
        part.forward = _bfloat16_forward(part.forward, device.type)
    try:
        yield model
    finally:
        for part, previous in zip(parts, saved):
            if previous is None:
                del part.forward
            else:
                part.forward = previous


def _bfloat16_forward(forward, device_type: str):
    def wrapped(*args, **kwargs):
        with torch.autocast(device_type, dtype=torch.bfloat16):
            return _to_float32(forward(*args, **kwargs))

    return wrapped


def _to_float32(value):
    """bfloat16 tensors in (possibly nested) dicts, lists and tuples as float32; the containers' types kept."""
    if isinstance(value, torch.Tensor):
        return value.float() if value.dtype == torch.bfloat16 else value
    if isinstance(value, dict):
        return type(value)((k, _to_float32(v)) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return type(value)(_to_float32(v) for v in value)
    return value
