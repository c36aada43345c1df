"""Training a mask method's detectors: one Mask R-CNN per fold, on that fold's generated masks.

``train_method`` writes ``<models>/<method>/<fold>.pt`` (weights), ``metrics.json`` (per fold: images, epochs,
the saved model's validation box/mask mAP, overall and per condition label of the validation
images, and the best epoch) and the provenance, and logs every epoch (losses, learning rate, validation mAP: the
curves) with DVCLive under ``<training>/<method>/<fold>/``; the seconds per epoch go to ``Layout.training_timing``
(a file of their own: the models folder's bytes are then the same on every run). The training samples go ``rect.meta["pyramid_levels"]``
steps down the pyramid, the very size ``Rectified.eval_image`` gives the detector at inference. Interrupted
training resumes from its last epoch (``checkpoint``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path

from landmarks.artifacts.atomic import atomic_dir, write_json_atomic
from landmarks.artifacts.errors import require
from landmarks.artifacts.layout import Layout
from landmarks.artifacts.rectified import PROVENANCE_JSON, Rectified
from landmarks.artifacts.timings import TRAINING_TIMING_KEYS, split_each
from landmarks.data.records import DataError
from landmarks.detect.augment import PhotometricAugmentation
from landmarks.detect.checkpoint import checkpoint_path, resume_or_restart, save_torch, training_key
from landmarks.detect.detector import DetectorSpec, build_detector
from landmarks.detect.infer import predict
from landmarks.detect.metrics import mean_average_precision_by
from landmarks.detect.precision import compute_kernels
from landmarks.detect.preprocess import preprocess_sample
from landmarks.detect.train import fit, resolve_device, split_train_val
from landmarks.detect.weights import WeightsError, load_state_dict
from landmarks.masks.coco import from_coco

START_CHOICES = ("imagenet", "pooled")  # train.start: the configured pretrained weights, or the pooled model
POOLED_WEIGHTS = "pooled.pt"  # inside Layout.pooled_model_of(method)


class TrainingFailed(ValueError):
    """A fold's training diverged or a training setting is unusable; one line naming the masks file and fold."""


@dataclass(frozen=True)
class TrainingSettings:
    """``fit``'s settings (see ``landmarks.detect.train``), where checkpoints go, and ``depends_on``: the model and
    training settings and seed as configured (JSON values), hashed into the checkpoints' names. ``augmentation``
    comes from the ``augment`` block (None when it is not enabled). ``start``: ``imagenet`` (the detector's
    pretrained weights) or ``pooled`` (the pooled model of ``landmarks.detect.pooled``, then fine-tuned)."""

    epochs: int
    batch_size: int
    lr: float
    warmup_iters: int
    lr_schedule: str
    early_stop_patience: int
    early_stop_metric: str
    augmentation: PhotometricAugmentation | None
    val_fraction: float
    skip_empty: bool
    device: str
    precision: str
    channels_last: bool
    grad_clip_norm: float
    spike_factor: float
    spike_window: int
    max_skipped_steps: int
    start: str
    seed: int
    checkpoints: Path
    depends_on: dict

    def fit_kwargs(self) -> dict:
        """The keyword arguments of ``fit`` these settings give (every training run passes them the same way)."""
        names = ("epochs", "batch_size", "lr", "warmup_iters", "lr_schedule", "early_stop_patience",
                 "early_stop_metric", "augmentation", "seed", "device", "skip_empty", "precision", "channels_last",
                 "grad_clip_norm", "spike_factor", "spike_window", "max_skipped_steps")
        return {name: getattr(self, name) for name in names}

    @classmethod
    def of(cls, train: Mapping, model: Mapping, seed: int, checkpoints: Path) -> TrainingSettings:
        """From the ``train`` and ``model`` settings as plain mappings (extra keys, e.g. threads, are ignored)."""
        built = ("seed", "checkpoints", "depends_on", "augmentation")
        picked = {f.name: train[f.name] for f in fields(cls) if f.name not in built}
        # Where checkpoints go does not change what is trained: kept out of their names.
        depends_on = {"model": dict(model), "train": {k: v for k, v in train.items() if k != "checkpoints"},
                      "seed": seed}
        return cls(**picked, augmentation=PhotometricAugmentation.of(train["augment"]), seed=int(seed),
                   checkpoints=Path(checkpoints), depends_on=depends_on)


def masks_command(path: Path, rect: Rectified) -> str:
    """The generate_masks command that writes the mask file ``path`` (``<masks>/<method>/<fold>.json``)."""
    return rect.command("stages.generate_masks", f"+method={Path(path).parent.name}")


def load_masks(path: Path, rect: Rectified) -> dict:
    """A fold's COCO masks (image id -> (N, H, W) bool), checked against the rectified images (one-line DataError
    naming the file)."""
    rerun = masks_command(path, rect)
    require(path, rerun, dvc=False)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise DataError(f"{path}: unreadable mask file ({exc})") from None
    info = doc.get("info") if isinstance(doc, dict) else None
    rect.check_made_from(path, info.get("rectified") if isinstance(info, dict) else None, rerun)
    masks = from_coco(doc, source=str(path))
    if not masks:
        raise DataError(f"{path}: mask file lists no images; re-run `{rerun}`")
    w, h = rect.meta["working_size"]
    for image_id, m in masks.items():
        if image_id not in rect.record_by_id:
            raise DataError(f"{path}: masks for unknown image {image_id!r}")
        if m.shape[1:] != (h, w):
            raise DataError(f"{path}: masks of {image_id} are {m.shape[2]}x{m.shape[1]}, its image is {w}x{h}")
    return masks


def training_samples(rect: Rectified, masks: dict) -> list[tuple]:
    """(image, masks) pairs in image-id order, at the evaluation resolution of ``rect``."""
    levels = int(rect.meta["pyramid_levels"])
    return [preprocess_sample(rect.image(i), masks[i], levels) for i in sorted(masks)]


def train_method(layout: Layout, rect: Rectified, method: str, detector: DetectorSpec,
                 settings: TrainingSettings) -> dict:
    """Train and publish every fold's detector of ``method``; returns the metrics (fold stem -> dict, the seconds
    per epoch included, which go to their own file). The finished models are the artifact: their checkpoints are
    removed once it is published."""
    results, checkpoints = {}, []
    with atomic_dir(layout.model_of(method)) as out:
        for fold in rect.folds:
            stem = layout.fold(fold.index)
            results[stem], ckpt = train_fold(layout, rect, method, fold.index, detector, settings, out)
            checkpoints.append(ckpt)
        kept, seconds = split_each(results, TRAINING_TIMING_KEYS)
        write_json_atomic(out / layout.names["metrics"], kept)
        write_json_atomic(out / PROVENANCE_JSON, {"rectified": rect.identity})
        rect.check_unchanged()  # a rectify meanwhile: publish nothing
        write_json_atomic(layout.training_timing(method), seconds)
    for ckpt in checkpoints:
        ckpt.unlink(missing_ok=True)
    return results


def train_fold(layout: Layout, rect: Rectified, method: str, fold: int, detector: DetectorSpec,
               settings: TrainingSettings, out: Path) -> tuple[dict, Path]:
    """Train fold ``fold``'s detector (resuming from its checkpoint), save its weights under ``out``; returns its
    metrics and the checkpoint path.

    The metrics' "final" are the saved model's validation metrics (its epoch is "model_epoch"; the best epoch's
    under early stopping), "final_by_condition" the same per condition label of the validation images
    (``{label: {...metrics, "n_val"}}``, a label without validation images absent; empty when the images carry no
    labels or there is no validation image), "best_epoch" the epoch of the best validation ``early_stop_metric``
    and "stopped_epoch" the last epoch trained."""
    from dvclive import Live  # heavy, and only training logs with it

    stem = layout.fold(fold)
    masks_file = layout.masks_of(method) / f"{stem}.json"
    masks = load_masks(masks_file, rect)
    ids = sorted(masks)  # training_samples' order
    samples = training_samples(rect, masks)
    train_idx, val_idx = split_train_val(len(samples), settings.val_fraction, settings.seed)
    model = build_detector(detector)
    depends_on = settings.depends_on
    if settings.start not in START_CHOICES:
        raise TrainingFailed(f"train.start={settings.start!r}: not one of {', '.join(START_CHOICES)}")
    if settings.start == "pooled":
        pooled_digest = start_from_pooled(model, layout, method, rect)
        depends_on = {**depends_on, "pooled": pooled_digest}  # another pooled model: another checkpoint
    ckpt = checkpoint_path(settings.checkpoints, rect.meta["dataset"], method, stem,
                           training_key(depends_on, masks_file, fold))
    train_samples = [samples[i] for i in train_idx]
    check_trainable(train_samples, settings, masks_file, f"fold {fold}",
                    [layout.masks_of(method) / layout.names["gallery"]])
    epoch_seconds: list[float] = []

    def run(resume: dict | None) -> dict:
        """``fit`` from ``resume`` (None: from the start), its curves logged from the first epoch."""
        live = Live(dir=str(layout.training_of(method) / stem), save_dvc_exp=False, dvcyaml=None, report=None)
        for past in (resume or {}).get("history", []):  # replay a resumed run's epochs so the curves are whole
            log_epoch(live, past)
        epoch_seconds[:] = list((resume or {}).get("epoch_seconds", []))
        started = time.perf_counter()

        def on_epoch(epoch: int, state: dict) -> None:
            nonlocal started
            epoch_seconds.append(time.perf_counter() - started)
            state["epoch_seconds"] = list(epoch_seconds)
            save_torch(ckpt, state)
            log_epoch(live, state["metrics"])
            started = time.perf_counter()

        if resume is not None:
            print(f"{method} fold {fold}: resuming after epoch {resume['epoch']} from {ckpt}")
        state = fit(model, train_samples, [samples[i] for i in val_idx], resume_state=resume, on_epoch=on_epoch,
                    **settings.fit_kwargs())
        live.end()
        return state

    try:
        state = resume_or_restart(ckpt, run, f"{method} fold {fold}")
    except (FloatingPointError, ValueError) as exc:  # a diverged run, or a bad train.* value; epochs done are kept
        raise TrainingFailed(f"{masks_file}: training {method} fold {fold} failed: {exc}") from None
    save_torch(out / f"{stem}.pt", state["model"])
    final = state["metrics"]
    metrics = {"start": settings.start, "n_images": len(samples), "n_train": len(train_idx), "n_val": len(val_idx),
               "n_masks": int(sum(len(s[1]) for s in samples)), "epochs": int(state["epoch"]),
               "precision": state["config"]["precision"], "kernels": compute_kernels(resolve_device(settings.device)),
               "seconds_per_epoch": float(sum(epoch_seconds) / max(len(epoch_seconds), 1)),
               "best_epoch": state["best_epoch"], "stopped_epoch": state["stopped_epoch"],
               "model_epoch": state["model_epoch"],
               "final": {k: float(v) for k, v in final.items() if isinstance(v, (int, float))},
               "final_by_condition": by_condition(model, [samples[i] for i in val_idx],
                                                  [ids[i] for i in val_idx], rect.conditions,
                                                  state["config"]["precision"])}
    return metrics, ckpt


def check_trainable(train_samples: list[tuple], settings: TrainingSettings, source, part: str,
                    galleries: list[Path] = ()) -> None:
    """One line (``TrainingFailed``) naming ``source`` (the masks file) and why no sample of ``part`` (``fold 0``)
    is left to train on, before ``fit`` says only "no training samples": no training image at all, or none with a
    mask while ``train.skip_empty`` drops those (the masks' ``galleries`` show what the method found)."""
    if not train_samples:
        raise TrainingFailed(f"{source}: no training image in {part} (all went to validation: "
                             f"train.val_fraction={settings.val_fraction}); lower train.val_fraction")
    if settings.skip_empty and not any(len(masks) for _, masks in train_samples):
        see = f"; see {', '.join(map(str, galleries))}" if galleries else ""
        raise TrainingFailed(f"{source}: no training image of {part} has a mask (train.skip_empty=true drops "
                             f"them){see}")


def start_from_pooled(model, layout: Layout, method: str, rect: Rectified) -> str:
    """Load the dataset's pooled ``method`` model into ``model`` (``train.start: pooled``); returns the digest it
    records. No pooled model there (missing, or the imagenet marker): ``TrainingFailed`` naming the file and the
    command that makes it."""
    folder = layout.pooled_model_of(method)
    weights = folder / POOLED_WEIGHTS
    command = rect.command("stages.pretrain", f"+method={method}", f"seed={layout.seed}", "train.start=pooled")
    if not weights.is_file():
        raise TrainingFailed(f"{weights}: no pooled model to start from (train.start=pooled); run `{command}`")
    try:
        doc = json.loads((folder / layout.names["metrics"]).read_text())
        model.load_state_dict(load_state_dict(weights))
    except (OSError, ValueError, WeightsError, RuntimeError) as exc:
        raise TrainingFailed(f"{weights}: unusable pooled model ({str(exc).splitlines()[0]}); run `{command}`") \
            from None
    return str(doc.get("digest")) if isinstance(doc, dict) else "unknown"


def by_condition(model, val_samples: list[tuple], val_ids: list[str], conditions: dict[str, str] | None,
                 precision: str) -> dict:
    """Validation mAP of ``model`` (the saved weights) per condition label of the validation images (see
    ``metrics.mean_average_precision_by``); images without a label are left out, and with no labels at all, or no
    validation image, the result is empty."""
    labelled = [(s, conditions[i]) for s, i in zip(val_samples, val_ids) if conditions and i in conditions]
    if not labelled:
        return {}
    detections = predict(model, [image for (image, _), _ in labelled], precision=precision)
    return mean_average_precision_by(detections, [m for (_, m), _ in labelled], [c for _, c in labelled])


def log_epoch(live, metrics: dict) -> None:
    """One DVCLive step of an epoch's numeric metrics."""
    for key, value in metrics.items():
        if isinstance(value, (int, float)):
            live.log_metric(key, float(value))
    live.next_step()
