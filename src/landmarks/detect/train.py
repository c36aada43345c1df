"""Training the detector: a plain loop in the style of torchvision's detection reference scripts.

Each epoch: shuffle, train with SGD (momentum, weight decay) under a per-iteration learning-rate schedule
(linear warm-up, then steps or a cosine decay), optionally on photometrically augmented samples (``augment``),
evaluate box and mask mAP on the validation samples (never augmented), and hand a snapshot of the whole training
state to ``on_epoch`` so the caller can write a checkpoint. With ``early_stop_patience`` training stops once the
validation metric has not improved for that many epochs, and the best epoch's weights are the result. Passing that snapshot back as
``resume_state`` continues exactly where it stopped: on the CPU, 2 epochs + 1 resumed epoch give bitwise the
same weights as 3 epochs in one go.

Determinism: the caller seeds model initialisation (``torch.manual_seed`` before ``build_model``); ``fit``
seeds the global torch generator (which torchvision's RPN and RoI samplers draw from) with ``seed``, shuffles
with a generator seeded from (seed, epoch), draws each training sample's augmentation from a generator seeded from
(seed, epoch, sample index), loads data in the main process, and turns on
``torch.use_deterministic_algorithms`` for its duration (warn-only, restored afterwards). Bitwise repeatability
holds on the CPU for a fixed number of threads; on a GPU it is best effort.

Stability: every step's gradient is clipped to a total L2 norm (``grad_clip_norm``), and a step whose loss is not
finite, or jumps above ``spike_factor`` times the median of the last ``spike_window`` accepted losses, or whose
gradient norm is not finite, is skipped (no update; the schedule goes on). More than ``max_skipped_steps`` skipped
steps in a row is a diverged run (``FloatingPointError``). Without these a Mask R-CNN trained from scratch on a
handful of small images diverges within a few steps: its first gradients reach norms of 1e5-1e8 (batch norm over
two images), and one full-rate step multiplies the loss a hundredfold (docs/detector.md, "When training diverges").

Samples are ``(image, masks)`` pairs at the evaluation resolution (see ``preprocess.preprocess_sample``):
image H x W x 3 uint8, masks (N, H, W) bool. Images without masks are kept as negatives by default
(torchvision trains on empty targets: every proposal is background), or skipped with ``skip_empty=True``.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections.abc import Callable, Sequence
from contextlib import contextmanager

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset
from torchvision.models.detection import MaskRCNN
from tqdm.auto import tqdm

from landmarks.detect.augment import PhotometricAugmentation, augment
from landmarks.detect.infer import predict, to_tensor
from landmarks.detect.metrics import mean_average_precision
from landmarks.detect.precision import mixed_precision, resolve_precision
from landmarks.detect.settings import check_training_settings
from landmarks.types.detections import Detections

Sample = tuple[np.ndarray, np.ndarray]


def split_train_val(n: int, fraction: float = 0.1, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A random split of ``range(n)`` into sorted (train, val) index arrays, ``round(fraction * n)`` for
    validation (at least one when fraction > 0 and n >= 2); the study's split is 9:1."""
    check_training_settings(val_fraction=fraction)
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


def augmentation_rng(seed: int, epoch: int, index: int) -> np.random.Generator:
    """The generator of sample ``index``'s augmentation in ``epoch`` (from 0): a function of the three only, so a
    resumed run, or one that visits the samples in another order, augments every sample the same way."""
    return np.random.default_rng(np.random.SeedSequence([seed, epoch, index]))


class _Samples(Dataset):
    """Training samples as torchvision tensors and targets; augmented (``augment``) when ``augmentation`` is set,
    each sample with ``augmentation_rng(seed, epoch, index)``. Set ``epoch`` before each epoch."""

    def __init__(self, samples: Sequence[Sample], augmentation: PhotometricAugmentation | None = None,
                 seed: int = 0):
        self.samples, self.augmentation, self.seed, self.epoch = samples, augmentation, seed, 0

    def __len__(self) -> int:
        return len(self.samples)

    def sample(self, i: int) -> Sample:
        """Sample ``i`` as this epoch trains on it (augmented or not), as arrays."""
        image, masks = self.samples[i]
        if self.augmentation is not None:
            image, masks = augment(image, masks, self.augmentation, augmentation_rng(self.seed, self.epoch, i))
        return image, masks

    def __getitem__(self, i: int):
        image, masks = self.sample(i)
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


def _plain(settings: dict) -> dict:
    """Ranges as lists: the config compares equal to itself after a trip through a checkpoint."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in settings.items()}


def _lr_factor(warmup_iters: int, milestones: list[int], gamma: float) -> Callable[[int], float]:
    """Per-iteration LR multiplier: linear warm-up from 1/1000 over ``warmup_iters``, then x gamma at each
    milestone (in iterations), as torchvision's reference (warm-up in the first epoch, MultiStepLR)."""

    def factor(it: int) -> float:
        warm = 1.0 if it >= warmup_iters else 1e-3 + (1 - 1e-3) * it / warmup_iters
        return warm * gamma ** bisect.bisect_right(milestones, it)

    return factor


def _cosine_factor(warmup_iters: int, total_iters: int) -> Callable[[int], float]:
    """Per-iteration LR multiplier: the same linear warm-up as ``_lr_factor``, then a cosine decay from 1 at
    ``warmup_iters`` to 0 at ``total_iters`` (all epochs' iterations), 0 after."""

    def factor(it: int) -> float:
        if it < warmup_iters:
            return 1e-3 + (1 - 1e-3) * it / warmup_iters
        span = total_iters - warmup_iters
        if span <= 0:
            return 1.0  # all of training is warm-up
        return 0.5 * (1.0 + math.cos(math.pi * min(it - warmup_iters, span) / span))

    return factor


@dataclasses.dataclass
class StepGuard:
    """The loss-spike guard of one run (see the module docstring): decides, per step, whether to apply it, and keeps
    what it needs to decide (the recent accepted losses, the skipped steps in a row) so a resumed run decides the
    same. ``spike_factor`` 0 turns the spike test off (non-finite losses are still skipped); ``max_skipped_steps`` 0
    stops at the first skipped step."""

    spike_factor: float
    spike_window: int
    max_skipped_steps: int
    recent: list[float] = dataclasses.field(default_factory=list)
    in_a_row: int = 0

    def __post_init__(self):
        check_training_settings(spike_factor=self.spike_factor, spike_window=self.spike_window,
                                max_skipped_steps=self.max_skipped_steps)

    def spike(self, loss: float) -> bool:
        """Whether a step of this loss is skipped: not finite, or above spike_factor x the recent median (judged
        once the window holds at least ``min(5, spike_window)`` losses: the first steps have no reference)."""
        if not math.isfinite(loss):
            return True
        enough = len(self.recent) >= min(5, self.spike_window)
        return bool(self.spike_factor and enough and loss > self.spike_factor * float(np.median(self.recent)))

    def accept(self, loss: float) -> None:
        self.recent = [*self.recent, float(loss)][-self.spike_window:]
        self.in_a_row = 0

    def skip(self) -> bool:
        """Count a skipped step; True when that makes more than ``max_skipped_steps`` in a row (the run diverged)."""
        self.in_a_row += 1
        return self.in_a_row > self.max_skipped_steps

    def state(self) -> dict:
        return {"recent": list(self.recent), "in_a_row": self.in_a_row}


def early_stop(values: Sequence[float], patience: int) -> tuple[int | None, bool]:
    """The stopping rule on a validation metric's history (higher is better), one value per epoch so far.

    Returns (best, stop): ``best`` the index of the best value (the first of equal ones: a later epoch must beat
    it to count as an improvement; None for an empty history) and ``stop`` whether the last ``patience`` epochs
    all failed to improve on it. ``patience`` 0 never stops.
    """
    if not len(values):
        return None, False
    best = int(np.argmax(np.asarray(values, dtype=float)))
    return best, patience > 0 and len(values) - 1 - best >= patience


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
    lr_schedule: str,
    early_stop_patience: int,
    early_stop_metric: str,
    augmentation: PhotometricAugmentation | None = None,
    seed: int = 0,
    device: str | torch.device = "auto",
    resume_state: dict | None = None,
    on_epoch: Callable[[int, dict], None] | None = None,
    progress: bool = True,
    skip_empty: bool = False,
    val_batch_size: int = 4,
    precision: str,
    channels_last: bool,
    grad_clip_norm: float,
    spike_factor: float,
    spike_window: int,
    max_skipped_steps: int,
) -> dict:
    """Train ``model`` in place for ``epochs`` epochs in all (resumed ones included); return the final state.

    epochs, batch_size, lr, warmup_iters, lr_schedule, early_stop_patience, early_stop_metric, precision,
    channels_last: no defaults, they are conf/train.yaml's.
    lr: the learning rate after warm-up (torchvision's reference is 0.02 for 16 images per batch).
    warmup_iters: iterations of linear warm-up at the start of training.
    lr_schedule: after warm-up, ``"step"`` multiplies the rate by lr_gamma after each epoch in lr_steps
        (torchvision's MultiStepLR; none: constant), ``"cosine"`` decays it to 0 over all ``epochs``' iterations
        (so, unlike under "step", a resumed run must keep ``epochs``).
    early_stop_patience: 0 trains all ``epochs``; k > 0 stops once the validation ``early_stop_metric`` (one of
        ``metrics.METRIC_NAMES``, e.g. "segm_map") has not improved for k epochs (``early_stop``), and then, or
        at the last epoch, loads the best epoch's weights into ``model`` and returns them. Without validation
        samples there is nothing to stop on: early stopping is off and the last epoch's weights are returned.
    augmentation: photometric augmentation of the training samples (``augment``; None: none), sample i of epoch
        e drawn with ``augmentation_rng(seed, e, i)``. Validation samples are never augmented.
    device: ``"auto"`` uses the GPU when there is one; the model is moved there.
    precision: ``"float32"``, ``"bfloat16"`` (mixed precision for the dense layers' forward passes, training
        and validation, ``precision.mixed_precision``; the weights, gradients and optimiser stay float32) or ``"auto"`` (bfloat16 where the device
        has it natively; see the ``precision`` module). bfloat16 needs no loss scaling (float32's exponent range).
    grad_clip_norm, spike_factor, spike_window, max_skipped_steps: the step guards of the module docstring
        (``torch.nn.utils.clip_grad_norm_``, ``StepGuard``); conf/train.yaml's. grad_clip_norm 0: no clipping.
    channels_last: keep the model's convolution weights in channels-last memory layout, which oneDNN's CPU
        convolutions (bfloat16 ones above all) run faster; the numbers are the same up to summation order.
    resume_state: a state passed to ``on_epoch`` earlier; training continues after its epoch. Its settings
        (all of this function's, except ``epochs``, and the sample counts) must equal these.
    on_epoch: called as ``on_epoch(epoch, state)`` after each epoch, epoch counting from 1, with state::

        {"epoch": completed epochs, "model", "optimizer", "scheduler": state dicts (CPU copies),
         "rng": {"torch": ..., "cuda": [...]}, "metrics": this epoch's metrics, "history": all epochs' metrics,
         "config": the training settings}

        metrics: "loss" and its parts (means over the epoch), "lr" at the epoch's end, and with validation
        samples the ``metrics.METRIC_NAMES`` (box and mask mAP, mAP@0.5). With early stopping on, the state also
        holds "best": {"epoch", "model"}, the best epoch so far and its weights. The state is a copy, safe to keep
        or to ``torch.save`` (write it to a temporary file and rename it for an atomic checkpoint).

    The returned state is the last one, except that its "model" and "metrics" are the returned weights' (the best
    epoch's under early stopping), and it adds "best_epoch" (the epoch, from 1, of the best validation
    ``early_stop_metric``; None without validation samples), "stopped_epoch" (the last epoch trained) and
    "model_epoch" (the epoch whose weights "model" holds).
    """
    device = resolve_device(device)
    precision = resolve_precision(precision, device)
    if skip_empty:
        train_samples = [s for s in train_samples if len(s[1]) > 0]
    if len(train_samples) == 0:
        raise ValueError("no training samples")
    check_training_settings(epochs=epochs, batch_size=batch_size, lr=lr, warmup_iters=warmup_iters,
                            lr_schedule=lr_schedule, early_stop_patience=early_stop_patience,
                            early_stop_metric=early_stop_metric, grad_clip_norm=grad_clip_norm)
    guard = StepGuard(spike_factor, spike_window, max_skipped_steps)
    stopping = early_stop_patience > 0 and len(val_samples) > 0
    config = dict(epochs=epochs, batch_size=batch_size, lr=lr, momentum=momentum, weight_decay=weight_decay,
                  lr_steps=list(lr_steps), lr_gamma=lr_gamma, warmup_iters=warmup_iters, seed=seed,
                  skip_empty=skip_empty, n_train=len(train_samples), n_val=len(val_samples), precision=precision,
                  channels_last=channels_last, lr_schedule=lr_schedule, early_stop_patience=early_stop_patience,
                  early_stop_metric=early_stop_metric, grad_clip_norm=grad_clip_norm, spike_factor=spike_factor,
                  spike_window=spike_window, max_skipped_steps=max_skipped_steps,
                  augmentation=None if augmentation is None else _plain(dataclasses.asdict(augmentation)))
    iters_per_epoch = math.ceil(len(train_samples) / batch_size)

    model.to(device)
    if channels_last:
        model.to(memory_format=torch.channels_last)
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.SGD(params, lr=lr, momentum=momentum, weight_decay=weight_decay)
    if lr_schedule == "cosine":
        factor = _cosine_factor(warmup_iters, epochs * iters_per_epoch)
    else:
        factor = _lr_factor(warmup_iters, sorted(step * iters_per_epoch for step in lr_steps), lr_gamma)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, factor)

    start_epoch, history, best = 0, [], None
    if resume_state is None:
        torch.manual_seed(seed)
    else:
        # Resuming under other settings would silently give a run that neither config describes; more epochs are
        # fine, except under a cosine schedule, whose decay spans all of them.
        saved = resume_state["config"]
        free = {"epochs"} if lr_schedule == "step" else set()
        changed = sorted(k for k in set(saved) | set(config) if k not in free and saved.get(k) != config.get(k))
        if changed:
            raise ValueError(f"resume_state was trained with other settings: {', '.join(changed)}")
        model.load_state_dict(resume_state["model"])
        optimizer.load_state_dict(resume_state["optimizer"])
        scheduler.load_state_dict(resume_state["scheduler"])
        start_epoch, history = resume_state["epoch"], list(resume_state["history"])
        best = resume_state.get("best")
        guard = dataclasses.replace(guard, **resume_state["guard"])  # the saved window and count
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
            "guard": guard.state(),
            "config": dict(config),
            **({"best": best} if stopping else {}),
        }

    def stop_now() -> bool:
        return stopping and early_stop([h[early_stop_metric] for h in history], early_stop_patience)[1]

    state = None
    dataset = _Samples(train_samples, augmentation, seed)
    with _deterministic():
        for epoch in range(start_epoch, epochs):
            if stop_now():  # checked first, so a run resumed after its stop trains no further
                break
            dataset.epoch = epoch
            # Shuffling depends on (seed, epoch) only, so a resumed run sees the same order.
            epoch_seed = int(np.random.SeedSequence([seed, epoch]).generate_state(1)[0])
            generator = torch.Generator().manual_seed(epoch_seed)
            loader = DataLoader(dataset, batch_size=batch_size, shuffle=True, generator=generator,
                                num_workers=0, collate_fn=_collate)
            model.train()
            sums: dict[str, float] = {}
            steps = {"accepted": 0, "skipped": 0, "clipped": 0, "norm_max": 0.0}
            bar = tqdm(loader, desc=f"epoch {epoch + 1}/{epochs}", disable=not progress, leave=False)
            for it, (images, targets) in enumerate(bar):
                images = [image.to(device) for image in images]
                targets = [{k: v.to(device) for k, v in t.items()} for t in targets]
                with mixed_precision(model, precision, device):
                    losses = model(images, targets)
                loss = sum(losses.values())
                optimizer.zero_grad(set_to_none=True)
                applied = not guard.spike(loss.item())
                if applied:
                    loss.backward()
                    # torch scales by min(1, max_norm / norm): by exactly 1 under the cap, so such steps are unchanged
                    norm = float(torch.nn.utils.clip_grad_norm_(params, grad_clip_norm or math.inf))
                    applied = math.isfinite(norm)
                    if applied:
                        steps["norm_max"] = max(steps["norm_max"], norm)
                        steps["clipped"] += int(0 < grad_clip_norm < norm)
                if applied:
                    optimizer.step()
                    guard.accept(loss.item())
                    steps["accepted"] += 1
                    for k, v in [("loss", loss), *losses.items()]:
                        sums[k] = sums.get(k, 0.0) + v.item()
                else:
                    optimizer.zero_grad(set_to_none=True)
                    steps["skipped"] += 1
                    if guard.skip():
                        parts = ", ".join(f"{k}={v.item():.4g}" for k, v in losses.items())
                        raise FloatingPointError(
                            f"diverged at epoch {epoch + 1}, iteration {it}: {guard.in_a_row} steps in a row skipped "
                            f"(loss {loss.item():.4g}, non-finite or over {spike_factor:g} x the recent median; "
                            f"max_skipped_steps={max_skipped_steps}): {parts}")
                scheduler.step()  # a skipped step still takes its place in the schedule
                bar.set_postfix(loss=f"{loss.item():.3f}")
            sums = sums or {"loss": math.nan}  # every step of the epoch skipped: no loss to average
            metrics = {"epoch": epoch + 1, **{k: v / max(steps["accepted"], 1) for k, v in sums.items()},
                       "lr": optimizer.param_groups[0]["lr"], "skipped_steps": steps["skipped"],
                       "clipped_steps": steps["clipped"], "grad_norm_max": steps["norm_max"]}
            if len(val_samples):
                detections = predict(model, [image for image, _ in val_samples], batch_size=val_batch_size,
                                     precision=precision)
                metrics.update(mean_average_precision(detections, [masks for _, masks in val_samples]))
            history.append(metrics)
            if stopping and early_stop([h[early_stop_metric] for h in history], 0)[0] == len(history) - 1:
                best = {"epoch": epoch + 1, "model": _cpu_copy(model.state_dict())}
            state = snapshot(epoch + 1, metrics)
            if on_epoch is not None:
                on_epoch(epoch + 1, state)
    if state is None:
        state = snapshot(start_epoch, history[-1] if history else {})
    return _final(model, state, history, early_stop_metric if len(val_samples) else None, best)


def _final(model: MaskRCNN, state: dict, history: list[dict], metric: str | None, best: dict | None) -> dict:
    """The returned state (see ``fit``): the best epoch's weights, loaded into ``model`` too, when ``best``."""
    best_index = early_stop([h[metric] for h in history], 0)[0] if metric is not None else None
    out = dict(state, best_epoch=None if best_index is None else best_index + 1, stopped_epoch=state["epoch"],
               model_epoch=state["epoch"])
    if best is not None:
        model.load_state_dict(best["model"])
        out.update(model=best["model"], metrics=history[best["epoch"] - 1], model_epoch=best["epoch"])
    return out
