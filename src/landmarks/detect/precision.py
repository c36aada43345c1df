"""Numeric precision of the detector's layers: float32, or bfloat16 mixed precision (``torch.autocast``).

Under bfloat16 autocast the convolutions and linear layers run in bfloat16 while losses, softmaxes, box
arithmetic and the weights themselves stay float32 (PyTorch's autocast op lists). On a CPU with native bfloat16
matrix units (Intel AMX or AVX512-BF16, used by oneDNN) this roughly halves the detector's inference time and
cuts a training step by about a third (``benchmarks/bench_detector.py``); on a CPU without them bfloat16 is
emulated and slower, so ``"auto"`` picks it only where it is native. Results differ from float32 by rounding:
the trained detectors and their scores are those of the precision the run used.
"""

from __future__ import annotations

from contextlib import AbstractContextManager

import torch

PRECISIONS = ("float32", "bfloat16", "auto")


def native_bfloat16(device: torch.device) -> bool:
    """Whether ``device`` runs bfloat16 matrix products natively (AMX / AVX512-BF16 CPUs, bf16-capable GPUs)."""
    if device.type == "cuda":
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported()
    if device.type == "cpu":
        checks = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")  # torch.cpu's capability probes
        return any(getattr(torch.cpu, name, lambda: False)() for name in checks)
    return False


def resolve_precision(precision: str, device: torch.device | str = "cpu") -> str:
    """``"float32"`` or ``"bfloat16"``; ``"auto"`` is bfloat16 where ``device`` has it natively, else float32."""
    if precision not in PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}; expected one of {PRECISIONS}")
    if precision == "auto":
        return "bfloat16" if native_bfloat16(torch.device(device)) else "float32"
    return precision


def autocast(precision: str, device: torch.device | str = "cpu") -> AbstractContextManager:
    """The autocast context for a resolved ``precision`` on ``device`` (disabled for float32)."""
    device = torch.device(device)
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=resolve_precision(precision, device) == "bfloat16")
