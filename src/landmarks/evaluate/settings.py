"""The score and report settings as plain values: ``conf/score.yaml`` and ``conf/report.yaml``'s ``viewer``.

The stages build them from the composed config (``ScoreSettings.from_dict(OmegaConf.to_container(cfg.score))``),
and so does the notebook, so that both use the values of ``conf/`` and nothing here has defaults of its own.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from landmarks.evaluate.errors import cdf_grid, scale_px


@dataclass(frozen=True)
class ScoreSettings:
    """``conf/score.yaml``: the failure threshold and CDF grid (pixels at ``reference_width``), the tests' level,
    the no-information reference, the calibrated test's permutations and the bootstrap over places."""

    failure_px: float
    reference_width: float
    cdf_max_px: float
    cdf_step_px: float
    tie_tolerance: float
    alpha: float
    reference_name: str
    reference_shift_px: float
    permutations: int
    bootstrap_resamples: int
    bootstrap_level: float
    bootstrap_seed: int

    @classmethod
    def from_dict(cls, score: Mapping) -> ScoreSettings:
        """From the ``score`` mapping as ``conf/score.yaml`` nests it (``reference.name``, ``bootstrap.level``)."""
        ref, boot = score["reference"], score["bootstrap"]
        return cls(failure_px=float(score["failure_px"]), reference_width=score["reference_width"],
                   cdf_max_px=float(score["cdf_max_px"]), cdf_step_px=float(score["cdf_step_px"]),
                   tie_tolerance=float(score["tie_tolerance"]), alpha=float(score["alpha"]),
                   reference_name=str(ref["name"]), reference_shift_px=float(ref["shift_px"]),
                   permutations=int(score["permutations"]), bootstrap_resamples=int(boot["resamples"]),
                   bootstrap_level=float(boot["level"]), bootstrap_seed=int(boot["seed"]))

    @property
    def bootstrap(self) -> dict:
        """The keyword arguments of every bootstrap call (``n_resamples``, ``seed``, ``level``)."""
        return dict(n_resamples=self.bootstrap_resamples, seed=self.bootstrap_seed, level=self.bootstrap_level)

    def scaling(self, width: float) -> dict:
        """The keyword arguments that put the threshold at the evaluation ``width`` (``threshold_px``, ``width``,
        ``reference_width``)."""
        return dict(threshold_px=self.failure_px, width=width, reference_width=self.reference_width)

    def threshold_at(self, width: float) -> float:
        """The failure threshold in pixels at the evaluation ``width``."""
        return scale_px(self.failure_px, width, self.reference_width)

    def cdf_grid(self, width: float) -> np.ndarray:
        return cdf_grid(self.cdf_max_px, self.cdf_step_px, width=width, reference_width=self.reference_width)


@dataclass(frozen=True)
class ViewerSettings:
    """``conf/report.yaml``'s ``viewer``: per representative, the ``largest`` errors and ``typical`` pairs (a
    sample between the error quartiles, drawn with ``seed``)."""

    largest: int
    typical: int
    seed: int

    @classmethod
    def from_dict(cls, viewer: Mapping) -> ViewerSettings:
        return cls(largest=int(viewer["largest"]), typical=int(viewer["typical"]), seed=int(viewer["seed"]))
