"""``Runs``: every combination's estimates on one dataset over the training seeds (the alignment files, read)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Runs:
    """Every combination's estimates on one dataset, one row per training seed.

    Attributes
    ----------
    seeds : list of int
        The training seeds, the row order of every array.
    gt : ndarray, shape (N,)
        Ground-truth shift of each evaluation pair (pixels at the evaluation width).
    places : ndarray, shape (N,)
        The place of each pair: the place of its map image.
    estimate, ok : dict of str to ndarray, shape (S, N)
        Estimated shift and the aligner's decided flag per combination. A combination that does not depend on the
        training seed (the SIFT baseline) repeats its one run in every row.
    seconds : dict of str to dict of str to ndarray, shape (S, N)
        Timing columns per combination: ``detect_s``, ``match_s``, ``seconds`` (the per-pair figure: query side),
        and ``map_s`` (the map image's teach-time seconds) when the alignment files carry it.
    conditions : ndarray of str, shape (N,), optional
        A per-pair condition label (e.g. day -> night), when the pairs carry one.
    """

    seeds: list[int]
    gt: np.ndarray
    places: np.ndarray
    estimate: dict[str, np.ndarray]
    ok: dict[str, np.ndarray]
    seconds: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    conditions: np.ndarray | None = None

    def with_constant(self, name: str, shift_px: float) -> "Runs":
        """These runs plus the no-information reference ``name``: the same estimate ``shift_px`` on every pair."""
        s, n = len(self.seeds), self.gt.size
        est = {**self.estimate, name: np.full((s, n), float(shift_px))}
        ok = {**self.ok, name: np.zeros((s, n), dtype=bool)}
        return Runs(self.seeds, self.gt, self.places, est, ok, dict(self.seconds), self.conditions)

    def errors(self, name: str) -> np.ndarray:
        return np.abs(self.estimate[name] - self.gt[None, :])
