"""Stage `train`: a Mask R-CNN per mask method and fold, trained on that fold's generated masks.

``python -m stages.train +method=optflow``. Writes ``<results>/<dataset>/models/<method>/fold<k>.pt`` (weights)
and ``metrics.json`` (per fold: epochs, seconds per epoch, validation box/mask mAP), and logs every epoch with
DVCLive under ``<results>/<dataset>/training/<method>/fold<k>/`` (``dvc plots show`` draws the curves).
Interrupted training resumes from its last epoch: a checkpoint per epoch is kept under ``.checkpoints/``, named by
a hash of everything the training depends on, so a checkpoint of other inputs is never resumed.
"""

from __future__ import annotations

import hashlib
import io
import json
import sys
import time
from pathlib import Path

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts import Layout, require
from landmarks.artifacts.atomic import atomic_dir, write_bytes_atomic, write_json_atomic
from landmarks.artifacts.rectified import PROVENANCE_JSON, Rectified
from landmarks.data.records import DataError
from landmarks.detect.preprocess import preprocess_sample
from landmarks.detect.train import fit, split_train_val
from landmarks.detect.weights import WeightsError
from landmarks.masks.coco import from_coco
from stages.cli import (
    PROJECT_ROOT,
    StageError,
    layout_of,
    resolve_path,
    selected_methods,
    stage_main,
)

CHECKPOINTS = PROJECT_ROOT / ".checkpoints"


def load_masks(path: Path, rect: Rectified) -> dict:
    """A fold's COCO masks, checked against the rectified images (one-line DataError naming the file)."""
    require(path, "python -m stages.generate_masks")
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise DataError(f"{path}: unreadable mask file ({exc})") from None
    info = doc.get("info") if isinstance(doc, dict) else None
    rect.check_made_from(path, info.get("rectified") if isinstance(info, dict) else None,
                         "python -m stages.generate_masks")
    masks = from_coco(doc, source=str(path))
    if not masks:
        raise DataError(f"{path}: mask file lists no images")
    w, h = rect.meta["working_size"]
    for image_id, m in masks.items():
        if image_id not in rect.record_by_id:
            raise DataError(f"{path}: masks for unknown image {image_id!r}")
        if m.shape[1:] != (h, w):
            raise DataError(f"{path}: masks of {image_id} are {m.shape[2]}x{m.shape[1]}, its image is {w}x{h}")
    return masks


def training_key(cfg: DictConfig, masks_file: Path, fold: int) -> str:
    text = json.dumps({"model": OmegaConf.to_container(cfg.model, resolve=True),
                       "train": OmegaConf.to_container(cfg.train, resolve=True), "seed": cfg.seed, "fold": fold},
                      sort_keys=True)
    digest = hashlib.sha256(text.encode())
    digest.update(masks_file.read_bytes())
    return digest.hexdigest()[:16]


def build_model(cfg: DictConfig):
    """The configured Mask R-CNN, seeded, with the configured pretrained weights."""
    weights = cfg.model.get("weights")
    weights = str(resolve_path(weights)) if weights else None
    if weights and not Path(weights).is_file():
        raise StageError(f"{weights}: weights file missing; run `python -m stages.fetch_weights` (or set model.weights=null)")
    torch.manual_seed(cfg.seed)  # model initialisation is part of the seeded run
    try:
        return instantiate(cfg.model.builder, weights=weights, _convert_="all")
    except WeightsError as exc:
        raise StageError(str(exc)) from None


def load_checkpoint(path: Path) -> dict | None:
    """The training state saved after an epoch, or None. A checkpoint is only a cache of training time: an
    unreadable one (corrupt, truncated, another format) is reported in one line, removed, and training starts
    over, so the result is the same as without it."""
    if not path.is_file():
        return None
    try:
        state = torch.load(path, weights_only=False, map_location="cpu")
        if not isinstance(state, dict) or not {"epoch", "model", "optimizer", "history"} <= set(state):
            raise ValueError("not a training checkpoint")
        return state
    except Exception as exc:  # torch.load raises many types (pickle, zip, EOF, runtime) for a damaged file
        print(f"warning: {path}: unreadable checkpoint ({type(exc).__name__}); training this fold from the start",
              file=sys.stderr)
        path.unlink(missing_ok=True)
        return None


def save_torch(path: Path, obj) -> None:
    buf = io.BytesIO()
    torch.save(obj, buf)
    write_bytes_atomic(path, buf.getvalue())


def train_fold(cfg: DictConfig, layout: Layout, rect: Rectified, name: str, fold, out: Path) -> dict:
    from dvclive import Live

    masks_file = layout.masks_of(name) / f"fold{fold.index}.json"
    masks = load_masks(masks_file, rect)
    ids = sorted(masks)
    samples = [preprocess_sample(rect.image(i), masks[i]) for i in ids]
    train_idx, val_idx = split_train_val(len(samples), cfg.train.val_fraction, cfg.seed)
    model = build_model(cfg)
    ckpt = CHECKPOINTS / rect.meta["dataset"] / name / f"fold{fold.index}-{training_key(cfg, masks_file, fold.index)}.pt"
    resume = load_checkpoint(ckpt)
    live_dir = layout.training_of(name) / f"fold{fold.index}"
    live = Live(dir=str(live_dir), save_dvc_exp=False, dvcyaml=None, report=None)
    for past in (resume or {}).get("history", []):  # replay a resumed run's epochs so the curves are whole
        _log_epoch(live, past)
    epoch_seconds = list((resume or {}).get("epoch_seconds", []))
    started = time.perf_counter()

    def on_epoch(epoch: int, state: dict) -> None:
        nonlocal started
        epoch_seconds.append(time.perf_counter() - started)
        state["epoch_seconds"] = list(epoch_seconds)
        save_torch(ckpt, state)
        _log_epoch(live, state["metrics"])
        started = time.perf_counter()

    if resume is not None:
        print(f"{name} fold {fold.index}: resuming after epoch {resume['epoch']} from {ckpt}")
    try:
        state = fit(model, [samples[i] for i in train_idx], [samples[i] for i in val_idx],
                    epochs=cfg.train.epochs, batch_size=cfg.train.batch_size, lr=cfg.train.lr,
                    warmup_iters=cfg.train.warmup_iters, seed=cfg.seed, device=cfg.train.device,
                    resume_state=resume, on_epoch=on_epoch, skip_empty=cfg.train.skip_empty,
                    precision=cfg.train.precision, channels_last=cfg.train.channels_last)
    except (FloatingPointError, ValueError) as exc:  # a diverged run, or a bad train.* value; epochs done are kept
        raise StageError(f"{masks_file}: training {name} fold {fold.index} failed: {exc}") from None
    live.end()
    save_torch(out / f"fold{fold.index}.pt", state["model"])
    final = state["history"][-1] if state["history"] else {}
    return {"n_images": len(samples), "n_train": len(train_idx), "n_val": len(val_idx),
            "n_masks": int(sum(len(s[1]) for s in samples)), "epochs": int(state["epoch"]),
            "precision": state["config"]["precision"],
            "seconds_per_epoch": float(sum(epoch_seconds) / max(len(epoch_seconds), 1)),
            "final": {k: float(v) for k, v in final.items() if isinstance(v, (int, float))}, "_ckpt": str(ckpt)}


def _log_epoch(live, metrics: dict) -> None:
    for key, value in metrics.items():
        if isinstance(value, (int, float)):
            live.log_metric(key, float(value))
    live.next_step()


def run_method(cfg: DictConfig, layout: Layout, rect: Rectified, name: str) -> None:
    results = {}
    with atomic_dir(layout.model_of(name)) as out:
        for fold in rect.folds:
            results[f"fold{fold.index}"] = train_fold(cfg, layout, rect, name, fold, out)
        ckpts = [r.pop("_ckpt") for r in results.values()]
        write_json_atomic(out / "metrics.json", results)
        write_json_atomic(out / PROVENANCE_JSON, {"rectified": rect.identity})
        rect.check_unchanged()  # a rectify meanwhile: publish nothing
    for c in ckpts:  # the finished model is the artifact now; its checkpoints are no longer needed
        Path(c).unlink(missing_ok=True)
    for k, r in results.items():
        f = r["final"]
        print(f"{name} {k}: {r['n_train']} train / {r['n_val']} val images, {r['seconds_per_epoch']:.1f} s/epoch, "
              f"bbox mAP {f.get('bbox_map', float('nan')):.3f}, segm mAP {f.get('segm_map', float('nan')):.3f}")


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    torch.set_num_threads(int(cfg.train.threads))
    for name in selected_methods(cfg):
        run_method(cfg, layout, rect, name)


main = stage_main(run)

if __name__ == "__main__":
    main()
