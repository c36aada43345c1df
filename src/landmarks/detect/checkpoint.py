"""Training checkpoints: a per-epoch cache of training time, named by what the training depends on.

A checkpoint is saved after every epoch and resumed from when training is interrupted. Its name carries a hash of
everything the training depends on (the model and training settings, the seed, the fold, the masks file's bytes:
``training_key``), so a checkpoint made from other inputs is never resumed. It is only a cache: an unreadable one
is reported, removed and ignored, so the model is the same as without it; so is one that ``fit`` refuses as made
with other settings (the name holds the configured ones; ``precision: auto`` resolves by the machine, so a
checkpoint of another machine can hold another precision): ``resume_or_restart``.
"""

from __future__ import annotations

import hashlib
import io
import json
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TypeVar

import torch

from landmarks.artifacts.atomic import write_bytes_atomic

CHECKPOINT_KEYS = {"epoch", "model", "optimizer", "history"}  # what ``fit`` saves in its state
# How ``landmarks.detect.train.fit`` starts the ValueError for a resume state of other settings.
OTHER_SETTINGS = "resume_state was trained with other settings"
T = TypeVar("T")


def training_key(depends_on: Mapping, masks_file: Path, fold: int) -> str:
    """16 hex digits of sha256 over ``depends_on`` (JSON values: model and training settings, seed), the fold index
    and the bytes of the fold's masks file."""
    text = json.dumps({**depends_on, "fold": int(fold)}, sort_keys=True)
    digest = hashlib.sha256(text.encode())
    digest.update(Path(masks_file).read_bytes())
    return digest.hexdigest()[:16]


def checkpoint_path(folder: Path, dataset: str, method: str, fold_stem: str, key: str) -> Path:
    """``<folder>/<dataset>/<method>/<fold stem>-<key>.pt``."""
    return Path(folder) / dataset / method / f"{fold_stem}-{key}.pt"


def load_checkpoint(path: Path) -> dict | None:
    """The training state saved after an epoch, or None. An unreadable one (corrupt, truncated, another format) is
    reported in one line on stderr, removed, and None is returned: training starts over, with the same result."""
    if not path.is_file():
        return None
    try:
        state = torch.load(path, weights_only=False, map_location="cpu")
        if not isinstance(state, dict) or not CHECKPOINT_KEYS <= set(state):
            raise ValueError("not a training checkpoint")
        return state
    except Exception as exc:  # torch.load raises many types (pickle, zip, EOF, runtime) for a damaged file
        print(f"warning: {path}: unreadable checkpoint ({type(exc).__name__}); training this fold from the start",
              file=sys.stderr)
        path.unlink(missing_ok=True)
        return None


def resume_or_restart(path: Path, train: Callable[[dict | None], T], what: str = "this fold") -> T:
    """``train(state)`` with the checkpoint at ``path`` (``load_checkpoint``: None when there is none or it is
    unreadable). A checkpoint that ``train`` refuses as made with other settings (``fit``'s ValueError
    ``OTHER_SETTINGS``) is treated as a damaged one: a warning naming it and the settings, removed, ``train(None)``
    (training ``what`` from the start)."""
    resume = load_checkpoint(path)
    try:
        return train(resume)
    except ValueError as exc:
        if resume is None or not str(exc).startswith(OTHER_SETTINGS):
            raise
        changed = str(exc)[len(OTHER_SETTINGS):].lstrip(": ") or "?"
    print(f"warning: {path}: checkpoint of other training settings ({changed}); removed, training {what} from the "
          "start", file=sys.stderr)
    path.unlink(missing_ok=True)
    return train(None)


def save_torch(path: Path, obj) -> None:
    """``torch.save`` to ``path`` atomically (a reader never sees half a file)."""
    buf = io.BytesIO()
    torch.save(obj, buf)
    write_bytes_atomic(path, buf.getvalue())
