"""A pooled start for a small real set's detector (issue 19): one Mask R-CNN trained on every other dataset's masks.

For a target dataset the sources are every candidate dataset but the target (``pooled_sources``), so the pooled
model never sees one of the target's images, training or evaluation. From each source it takes the masks of every
fold (``<masks>/<method>/<fold>.json``); masks exist only on a fold's training images, and an image in several
folds' training sets is taken once, with the masks of its lowest fold. The target's own detectors then start from
these weights instead of the ImageNet/COCO ones (``train.start: pooled``, ``train_folds.train_fold``) and
fine-tune on the target's masks as usual.

``train_pooled`` writes ``pooled.pt`` (weights) and ``metrics.json`` (sources, images per source, epochs, the
validation mAP, and ``digest``: what the model was trained from, see ``pooled_digest``) into the target's pooled
folder (``Layout.pooled_model_of``) atomically. The stage retrains only when the digest changes.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from landmarks.artifacts.atomic import atomic_dir, write_json_atomic
from landmarks.artifacts.errors import require
from landmarks.artifacts.layout import Layout
from landmarks.artifacts.rectified import Rectified
from landmarks.detect.checkpoint import checkpoint_path, resume_or_restart, save_torch
from landmarks.detect.detector import DetectorSpec, build_detector
from landmarks.detect.train import fit, split_train_val
from landmarks.detect.train_folds import (
    POOLED_WEIGHTS,
    TrainingFailed,
    TrainingSettings,
    check_trainable,
    load_masks,
    training_samples,
)


@dataclass(frozen=True)
class PooledSource:
    """One source dataset of a pooled model: its layout (for its masks) and its rectified images."""

    name: str
    layout: Layout
    rect: Rectified


def pooled_sources(target: str, datasets_available: Sequence[str]) -> list[str]:
    """Every candidate source but the target, in the configured order (duplicates once)."""
    return [d for d in dict.fromkeys(datasets_available) if d != target]


def mask_files(source: PooledSource, method: str) -> list[Path]:
    """The source's mask file of every fold, in fold order; a missing one: one line naming it and its command."""
    command = source.rect.command("stages.generate_masks", f"+method={method}")
    return [require(source.layout.masks_of(method) / f"{source.layout.fold(f.index)}.json", command, dvc=False)
            for f in source.rect.folds]


def pooled_samples(sources: Sequence[PooledSource], method: str) -> tuple[list[tuple], dict[str, int]]:
    """The (image, masks) pairs of every source's folds (each source's images at its evaluation resolution; an image
    once, with its lowest fold's masks) and the number of images per source."""
    samples, counts = [], {}
    for source in sources:
        masks = {}
        for path in mask_files(source, method):
            for image_id, m in load_masks(path, source.rect).items():
                masks.setdefault(image_id, m)
        samples += training_samples(source.rect, masks)
        counts[source.name] = len(masks)
    return samples, counts


def pooled_digest(sources: Sequence[PooledSource], method: str, settings: TrainingSettings) -> str:
    """sha256 over the training settings (``settings.depends_on``: model, train, seed, as JSON), the method, the
    sources' names and the bytes of each source's mask files (which record the rectified artifact they were made
    from); 16 hex digits."""
    digest = hashlib.sha256(json.dumps({"depends_on": settings.depends_on, "method": method,
                                        "sources": [s.name for s in sources]}, sort_keys=True).encode())
    for source in sources:
        for path in mask_files(source, method):
            digest.update(f"\n{source.name}/{path.name}\n".encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def recorded_digest(folder: Path, metrics_name: str) -> str | None:
    """The digest a pooled folder's model was trained from; None without a model (none, or the imagenet marker)."""
    try:
        doc = json.loads((Path(folder) / metrics_name).read_text())
    except (OSError, ValueError):
        return None
    if not (Path(folder) / POOLED_WEIGHTS).is_file() or not isinstance(doc, dict):
        return None
    return doc.get("digest")


def train_pooled(target: str, sources: Sequence[PooledSource], method: str, detector: DetectorSpec,
                 settings: TrainingSettings, folder: Path, metrics_name: str) -> dict:
    """Train one detector on the pooled samples of ``sources`` (``fit`` with ``settings``, validation split as
    ``train`` splits a fold), publish ``pooled.pt`` and ``metrics_name`` into ``folder``; returns the metrics."""
    if target in {s.name for s in sources}:
        raise TrainingFailed(f"pooled {method} model of {target}: {target} is among its own sources")
    digest = pooled_digest(sources, method, settings)
    samples, counts = pooled_samples(sources, method)
    if not samples:
        raise TrainingFailed(f"pooled {method} model of {target}: the sources {list(counts)} have no masked image")
    train_idx, val_idx = split_train_val(len(samples), settings.val_fraction, settings.seed)
    model = build_detector(detector)
    ckpt = checkpoint_path(settings.checkpoints, f"pooled-{target}", method, "pooled", digest)
    train_samples = [samples[i] for i in train_idx]
    check_trainable(train_samples, settings, f"pooled {method} model of {target}", f"its sources {list(counts)}",
                    [s.layout.masks_of(method) / s.layout.names["gallery"] for s in sources])

    def run(resume: dict | None) -> dict:
        return fit(model, train_samples, [samples[i] for i in val_idx], resume_state=resume,
                   on_epoch=lambda epoch, st: save_torch(ckpt, st), **settings.fit_kwargs())

    try:
        state = resume_or_restart(ckpt, run, f"the pooled {method} model of {target}")
    except (FloatingPointError, ValueError) as exc:
        raise TrainingFailed(f"pooled {method} model of {target} (sources {list(counts)}): training failed: {exc}") \
            from None
    metrics = {"start": "pooled", "target": target, "method": method, "sources": list(counts),
               "n_images": counts, "n_train": len(train_idx), "n_val": len(val_idx), "epochs": int(state["epoch"]),
               "model_epoch": state["model_epoch"],
               "final": {k: float(v) for k, v in state["metrics"].items() if isinstance(v, (int, float))},
               "digest": digest}
    with atomic_dir(folder) as out:
        save_torch(out / POOLED_WEIGHTS, state["model"])
        write_json_atomic(out / metrics_name, metrics)
    ckpt.unlink(missing_ok=True)
    return metrics
