"""Reading the rectify stage's artifact: the one description of the dataset every later stage uses."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from landmarks.data.imageio import read_label_png, read_rgb
from landmarks.data.rectify import pyramid_down
from landmarks.data.records import ImageRecord, Pair
from landmarks.data.split import Fold

from stages.common import require

RECORDS_CSV, PAIRS_CSV, FOLDS_JSON, META_JSON = "records.csv", "pairs.csv", "folds.json", "meta.json"
IMAGES_DIR, LABELS_DIR = "images", "labels"


@dataclass
class Rectified:
    """Rectified images (working resolution), records, evaluation pairs (gt at the evaluation width), folds."""

    root: Path

    @classmethod
    def open(cls, root: Path) -> "Rectified":
        require(root / META_JSON, "python -m stages.rectify")
        return cls(root)

    @cached_property
    def meta(self) -> dict:
        return json.loads((self.root / META_JSON).read_text())

    @cached_property
    def records(self) -> list[ImageRecord]:
        df = pd.read_csv(self.root / RECORDS_CSV, dtype={"image_id": str})
        return [ImageRecord(r.image_id, int(r.place), int(r.traversal), float(r.time)) for r in df.itertuples()]

    @cached_property
    def record_by_id(self) -> dict[str, ImageRecord]:
        return {r.image_id: r for r in self.records}

    @cached_property
    def pairs(self) -> list[Pair]:
        df = pd.read_csv(self.root / PAIRS_CSV, dtype={"map_id": str, "query_id": str})
        return [Pair(int(r.pair_id), r.map_id, r.query_id, float(r.gt_px)) for r in df.itertuples()]

    @cached_property
    def folds(self) -> list[Fold]:
        raw = json.loads((self.root / FOLDS_JSON).read_text())
        return [Fold(f["index"], tuple(f["train_ids"]), tuple(f["eval_pair_ids"])) for f in raw]

    @cached_property
    def eval_pairs(self) -> list[Pair]:
        """Every pair scored, in pair order; each belongs to exactly one fold."""
        ids = {pid for f in self.folds for pid in f.eval_pair_ids}
        return [p for p in self.pairs if p.pair_id in ids]

    def fold_of_pair(self) -> dict[int, int]:
        return {pid: f.index for f in self.folds for pid in f.eval_pair_ids}

    def image_path(self, image_id: str) -> Path:
        return self.root / IMAGES_DIR / f"{image_id}.png"

    def image(self, image_id: str) -> np.ndarray:
        """Working-resolution RGB image (mask generation)."""
        return read_rgb(self.image_path(image_id))

    def eval_image(self, image_id: str) -> np.ndarray:
        """Evaluation-resolution RGB image (network and alignment): one pyramid level below the working one."""
        return pyramid_down(self.image(image_id), int(self.meta["pyramid_levels"]))

    def has_labels(self) -> bool:
        return (self.root / LABELS_DIR).is_dir()

    def labels(self, image_id: str) -> np.ndarray:
        return read_label_png(self.root / LABELS_DIR / f"{image_id}.png")
