"""Training the detector: a plain loop in the style of torchvision's detection reference scripts.

Each epoch: shuffle, train with SGD (momentum, weight decay) under a per-iteration learning-rate schedule
(linear warm-up, then steps), evaluate box and mask mAP on the validation samples, and hand a snapshot of the
whole training state to ``on_epoch`` so the caller can write a checkpoint. Passing that snapshot back as
``resume_state`` continues exactly where it stopped: on the CPU, 2 epochs + 1 resumed epoch give bitwise the
same weights as 3 epochs in one go.

Determinism: the caller seeds model initialisation (``torch.manual_seed`` before ``build_model``); ``fit``
seeds the global torch generator (which torchvision's RPN and RoI samplers draw from) with ``seed``, shuffles
with a generator seeded from (seed, epoch), loads data in the main process, and turns on
``torch.use_deterministic_algorithms`` for its duration (warn-only, restored afterwards). Bitwise repeatability
holds on the CPU for a fixed number of threads; on a GPU it is best effort.

Samples are ``(image, masks)`` pairs at the evaluation resolution (see ``preprocess.preprocess_sample``):
image H x W x 3 uint8, masks (N, H, W) bool. Images without masks are kept as negatives by default
(torchvision trains on empty targets: every proposal is background), or skipped with ``skip_empty=True``.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from contextlib import contextmanager

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset
from torchvision.models.detection import MaskRCNN
from tqdm.auto import tqdm

from landmarks.detect.detections import Detections
from landmarks.detect.infer import predict, to_tensor
from landmarks.detect.metrics import mean_average_precision
from landmarks.detect.precision import mixed_precision, resolve_precision

Sample = tuple[np.ndarray, np.ndarray]


def split_train_val(n: int, fraction: float = 0.1, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A random split of ``range(n)`` into sorted (train, val) index arrays, ``round(fraction * n)`` for
    validation (at least one when fraction > 0 and n >= 2); the study's split is 9:1."""
    if not 0 <= fraction < 1:
        raise ValueError(f"fraction must be in [0, 1), got {fraction}")
    n_val = int(round(fraction * n))
    if fraction > 0 and n >= 2:
        n_val = max(n_val, 1)
    order = np.random.default_rng(seed).permutation(n)
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def resolve_device(device: str | torch.device = "auto") -> torch.device:
    """``"auto"``: the GPU when there is one, else the CPU; anything else as ``torch.device`` reads it."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def make_target(image: np.ndarray, masks: np.ndarray) -> dict[str, torch.Tensor]:
    """The torchvision training target for one sample: boxes (the masks' bounding boxes), labels (all 1,
    landmark) and uint8 masks. Empty masks are dropped; no masks gives an empty (negative) target."""
    masks = np.asarray(masks, dtype=bool)
    if masks.ndim != 3 or masks.shape[1:] != np.shape(image)[:2]:
        raise ValueError(f"masks of shape {masks.shape} do not match an image of shape {np.shape(image)}")
    det = Detections.from_masks(masks)
    return {
        "boxes": torch.from_numpy(det.boxes),
        "labels": torch.ones(len(det), dtype=torch.int64),
        "masks": torch.from_numpy(det.masks.astype(np.uint8)),
    }


class _Samples(Dataset):
    def __init__(self, samples: Sequence[Sample]):
        self.samples = samples

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, i: int):
        image, masks = self.samples[i]
        return to_tensor(image), make_target(image, masks)


def _collate(batch):
    return tuple(zip(*batch))  # detection models take lists of images and targets of different sizes


@contextmanager
def _deterministic():
    """Deterministic algorithms for the duration of the block; the previous global settings come back after."""
    saved = (
        torch.are_deterministic_algorithms_enabled(),
        torch.is_deterministic_algorithms_warn_only_enabled(),
        torch.backends.cudnn.deterministic,
        torch.backends.cudnn.benchmark,
    )
    torch.use_deterministic_algorithms(True, warn_only=True)
    torch.backends.cudnn.deterministic, torch.backends.cudnn.benchmark = True, False
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(saved[0], warn_only=saved[1])
        torch.backends.cudnn.deterministic, torch.backends.cudnn.benchmark = saved[2], saved[3]


def _cpu_copy(obj):
    """A deep copy with every tensor on the CPU, so a snapshot stays valid while training goes on."""
    if isinstance(obj, torch.Tensor):
        return obj.detach().to("cpu", copy=True)
    if isinstance(obj, dict):
        return {k: _cpu_copy(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_cpu_copy(v) for v in obj)
    return obj


def _lr_factor(warmup_iters: int, milestones: list[int], gamma: float) -> Callable[[int], float]:
    """Per-iteration LR multiplier: linear warm-up from 1/1000 over ``warmup_iters``, then x gamma at each
    milestone (in iterations), as torchvision's reference (warm-up in the first epoch, MultiStepLR)."""

    def factor(it: int) -> float:
        warm = 1.0 if it >= warmup_iters else 1e-3 + (1 - 1e-3) * it / warmup_iters
        return warm * gamma ** bisect.bisect_right(milestones, it)

    return factor


def fit(
    model: MaskRCNN,
    train_samples: Sequence[Sample],
    val_samples: Sequence[Sample] = (),
    *,
    epochs: int,
    batch_size: int,
    lr: float,
    momentum: float = 0.9,
    weight_decay: float = 1e-4,
    lr_steps: Sequence[int] = (),
    lr_gamma: float = 0.1,
    warmup_iters: int,
    seed: int = 0,
    device: str | torch.device = "auto",
    resume_state: dict | None = None,
    on_epoch: Callable[[int, dict], None] | None = None,
    progress: bool = True,
    skip_empty: bool = False,
    val_batch_size: int = 4,
    precision: str,
    channels_last: bool,
) -> dict:
    """Train ``model`` in place for ``epochs`` epochs in all (resumed ones included); return the final state.

    epochs, batch_size, lr, warmup_iters, precision, channels_last: no defaults, they are conf/train.yaml's.
    lr: the learning rate after warm-up (torchvision's reference is 0.02 for 16 images per batch). lr_steps: epochs after which the rate is multiplied by lr_gamma.
    warmup_iters: iterations of linear warm-up at the start of training.
    device: ``"auto"`` uses the GPU when there is one; the model is moved there.
    precision: ``"float32"``, ``"bfloat16"`` (mixed precision for the dense layers' forward passes, training
        and validation, ``precision.mixed_precision``; the weights, gradients and optimiser stay float32) or ``"auto"`` (bfloat16 where the device
        has it natively; see the ``precision`` module). bfloat16 needs no loss scaling (float32's exponent range).
    channels_last: keep the model's convolution weights in channels-last memory layout, which oneDNN's CPU
        convolutions (bfloat16 ones above all) run faster; the numbers are the same up to summation order.
    resume_state: a state passed to ``on_epoch`` earlier; training continues after its epoch. Its settings
        (all of this function's, except ``epochs``, and the sample counts) must equal these.
    on_epoch: called as ``on_epoch(epoch, state)`` after each epoch, epoch counting from 1, with state::

        {"epoch": completed epochs, "model", "optimizer", "scheduler": state dicts (CPU copies),
         "rng": {"torch": ..., "cuda": [...]}, "metrics": this epoch's metrics, "history": all epochs' metrics,
         "config": the training settings}

        metrics: "loss" and its parts (means over the epoch), "lr" at the epoch's end, and with validation
        samples the ``metrics.METRIC_NAMES`` (box and mask mAP, mAP@0.5). The state is a copy, safe to keep or
        to ``torch.save`` (write it to a temporary file and rename it for an atomic checkpoint).
    """
    device = resolve_device(device)
    precision = resolve_precision(precision, device)
    if skip_empty:
        train_samples = [s for s in train_samples if len(s[1]) > 0]
    if len(train_samples) == 0:
        raise ValueError("no training samples")
    config = dict(epochs=epochs, batch_size=batch_size, lr=lr, momentum=momentum, weight_decay=weight_decay,
                  lr_steps=list(lr_steps), lr_gamma=lr_gamma, warmup_iters=warmup_iters, seed=seed,
                  skip_empty=skip_empty, n_train=len(train_samples), n_val=len(val_samples), precision=precision,
                  channels_last=channels_last)
    iters_per_epoch = math.ceil(len(train_samples) / batch_size)

    model.to(device)
    if channels_last:
        model.to(memory_format=torch.channels_last)
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.SGD(params, lr=lr, momentum=momentum, weight_decay=weight_decay)
    milestones = sorted(step * iters_per_epoch for step in lr_steps)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, _lr_factor(warmup_iters, milestones, lr_gamma))

    start_epoch, history = 0, []
    if resume_state is None:
        torch.manual_seed(seed)
    else:
        # Resuming under other settings would silently give a run that neither config describes.
        saved = resume_state["config"]
        changed = sorted(k for k in set(saved) | set(config) if k != "epochs" and saved.get(k) != config.get(k))
        if changed:
            raise ValueError(f"resume_state was trained with other settings: {', '.join(changed)}")
        model.load_state_dict(resume_state["model"])
        optimizer.load_state_dict(resume_state["optimizer"])
        scheduler.load_state_dict(resume_state["scheduler"])
        start_epoch, history = resume_state["epoch"], list(resume_state["history"])
        torch.set_rng_state(resume_state["rng"]["torch"])
        if torch.cuda.is_available() and resume_state["rng"]["cuda"]:
            torch.cuda.set_rng_state_all(resume_state["rng"]["cuda"])

    def snapshot(epoch: int, metrics: dict) -> dict:
        return {
            "epoch": epoch,
            "model": _cpu_copy(model.state_dict()),
            "optimizer": _cpu_copy(optimizer.state_dict()),
            "scheduler": _cpu_copy(scheduler.state_dict()),
            "rng": {
                "torch": torch.get_rng_state(),
                "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
            },
            "metrics": metrics,
            "history": list(history),
            "config": dict(config),
        }

    state = None
    dataset = _Samples(train_samples)
    with _deterministic():
        for epoch in range(start_epoch, epochs):
            # Shuffling depends on (seed, epoch) only, so a resumed run sees the same order.
            epoch_seed = int(np.random.SeedSequence([seed, epoch]).generate_state(1)[0])
            generator = torch.Generator().manual_seed(epoch_seed)
            loader = DataLoader(dataset, batch_size=batch_size, shuffle=True, generator=generator,
                                num_workers=0, collate_fn=_collate)
            model.train()
            sums: dict[str, float] = {}
            bar = tqdm(loader, desc=f"epoch {epoch + 1}/{epochs}", disable=not progress, leave=False)
            for it, (images, targets) in enumerate(bar):
                images = [image.to(device) for image in images]
                targets = [{k: v.to(device) for k, v in t.items()} for t in targets]
                with mixed_precision(model, precision, device):
                    losses = model(images, targets)
                loss = sum(losses.values())
                if not torch.isfinite(loss):
                    parts = ", ".join(f"{k}={v.item():.4g}" for k, v in losses.items())
                    raise FloatingPointError(f"non-finite loss at epoch {epoch + 1}, iteration {it}: {parts}")
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                scheduler.step()
                for k, v in [("loss", loss), *losses.items()]:
                    sums[k] = sums.get(k, 0.0) + v.item()
                bar.set_postfix(loss=f"{loss.item():.3f}")
            metrics = {"epoch": epoch + 1, **{k: v / iters_per_epoch for k, v in sums.items()},
                       "lr": optimizer.param_groups[0]["lr"]}
            if len(val_samples):
                detections = predict(model, [image for image, _ in val_samples], batch_size=val_batch_size,
                                     precision=precision)
                metrics.update(mean_average_precision(detections, [masks for _, masks in val_samples]))
            history.append(metrics)
            state = snapshot(epoch + 1, metrics)
            if on_epoch is not None:
                on_epoch(epoch + 1, state)
    return state if state is not None else snapshot(start_epoch, history[-1] if history else {})
