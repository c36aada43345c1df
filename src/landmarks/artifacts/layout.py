"""Where every artifact of one dataset lives: the results layout, from ``pipeline.layout`` (also read by dvc.yaml)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Combination:
    """A mask method and an aligner: one row of the study's tables."""

    method: str
    aligner: str

    @property
    def name(self) -> str:
        return f"{self.method}-{self.aligner}"


@dataclass(frozen=True)
class Layout:
    """The results layout of one dataset, from ``pipeline.results`` and ``pipeline.layout`` (also read by dvc.yaml).

    What depends on the training seed (models, training curves, detections, the landmark combinations' alignments)
    lives under ``<dataset>/seeds/<seed>/``; the seed-independent rest (rectified images, masks, the baseline's
    alignment, scores and reports over every seed) directly under ``<dataset>/``. :meth:`for_seed` gives another
    seed's layout.
    """

    root: Path
    names: dict
    seed: int
    baseline_method: str

    def __getattr__(self, key: str) -> Path:
        try:
            return self.root / self.names[key]
        except KeyError:
            raise AttributeError(key) from None

    def for_seed(self, seed: int) -> "Layout":
        return dataclasses.replace(self, seed=int(seed))

    @property
    def seed_root(self) -> Path:
        return self.root / self.names["seeds"] / str(self.seed)

    def pooled_model_of(self, method: str) -> Path:
        """The start for this dataset's ``method`` detector: one trained on every other dataset's masks (leave this
        dataset out), under ``<results>/pooled/<dataset>/seeds/<seed>/models/<method>``; never inside this
        dataset's own folder, so no run on this dataset replaces it and it never sees this dataset's images."""
        return (self.results_root / self.names["pooled"] / self.root.name / self.names["seeds"] / str(self.seed)
                / self.names["models"] / method)

    def fold(self, index: int) -> str:
        """The per-fold file stem (``fold0``) inside masks, models, detections and training folders."""
        return self.names["fold"].format(index=int(index))

    @property
    def results_root(self) -> Path:
        """``<results>/``, above every dataset's folder (the cross-dataset summary lives there)."""
        return self.root.parent

    def masks_of(self, method: str) -> Path:
        return self.masks / method

    def model_of(self, method: str) -> Path:
        return self.seed_root / self.names["models"] / method

    def training_of(self, method: str) -> Path:
        return self.seed_root / self.names["training"] / method

    def detections_of(self, method: str) -> Path:
        return self.seed_root / self.names["detections"] / method

    def alignment_csv(self, method: str, aligner: str) -> Path:
        """The baseline method's alignments use no detections, so no seed: they stay under ``<dataset>/``."""
        return self._combination_root(method) / self.names["alignment"] / f"{method}-{aligner}.csv"

    def alignment_timing_csv(self, method: str, aligner: str) -> Path:
        """The seconds of :meth:`alignment_csv`'s pairs (``pair_id`` and the timing columns), in a file of their own."""
        return self._combination_root(method) / self.names["timing"] / "align" / f"{method}-{aligner}.csv"

    def masks_timing(self, method: str) -> Path:
        """The generate_masks stage's seconds for ``method`` (seed-independent, as the masks)."""
        return self.root / self.names["timing"] / "generate_masks" / f"{method}.json"

    def training_timing(self, method: str) -> Path:
        """The train stage's seconds per epoch of each fold of ``method``."""
        return self.seed_root / self.names["timing"] / "train" / f"{method}.json"

    def detections_timing(self, method: str) -> Path:
        """The infer stage's seconds per evaluation image of each fold of ``method``."""
        return self.seed_root / self.names["timing"] / "infer" / f"{method}.json"

    @property
    def navigation_timing(self) -> Path:
        """The navigate stage's wall-clock seconds, under ``<results>/timing/`` (outside the dataset's timing folder,
        which score and report read: navigate runs after them)."""
        return self.results_root / self.names["timing"] / "navigate" / f"{self.root.name}.json"

    def _combination_root(self, method: str) -> Path:
        return self.root if method == self.baseline_method else self.seed_root
