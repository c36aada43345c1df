"""Combinations compared on the same pairs, condition by condition: what the studies' tables show.

For each condition label of the pairs (``pairs.csv``'s ``condition``: ``night-day``, ``summer-winter``, ...) and for
all pairs: a combination's scores (:func:`landmarks.evaluate.errors.score`, the score stage's own: mean and median
error, failures over the run's threshold, undecided pairs) and its mean error minus a reference's on the same pairs
with a percentile bootstrap interval resampling places (:func:`landmarks.evaluate.inference.bootstrap_mean`; a
place's pairs, of every seed, stay together), and the Wilcoxon signed-rank test against the reference on per-place
mean errors, Holm over the combinations compared (:func:`paired_tests`). Everything takes a
:class:`~landmarks.types.runs.Runs`: several training seeds pool (a seed-free baseline repeats its one run in every
row).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from landmarks.evaluate.errors import Scores, score
from landmarks.evaluate.inference import (
    Interval,
    PairedTest,
    bootstrap_mean,
    place_bootstrap_weights,
    place_means,
    wilcoxon_tests,
)
from landmarks.types.runs import Runs

ALL = "all"  # the panel of every pair


def condition_masks(runs: Runs) -> dict[str, np.ndarray]:
    """``"all"`` and then each condition label of the pairs (sorted) -> the (N,) bool mask of its pairs; only
    ``"all"`` when the pairs carry no condition."""
    n = runs.gt.size
    masks = {ALL: np.ones(n, bool)}
    if runs.conditions is not None:
        conditions = np.asarray(runs.conditions).astype(str)
        masks.update({c: conditions == c for c in sorted(set(conditions.tolist()))})
    return masks


def n_places(runs: Runs, mask: np.ndarray) -> int:
    """How many distinct places the pairs of ``mask`` show."""
    return int(np.unique(np.asarray(runs.places)[mask]).size)


def condition_scores(runs: Runs, name: str, masks: Mapping[str, np.ndarray], threshold_px: float
                     ) -> dict[str, Scores]:
    """Combination ``name``'s :class:`Scores` on each mask's pairs, every seed's pooled; ``threshold_px`` is the
    failure threshold in the errors' pixels (the evaluation width's)."""
    est, ok = np.atleast_2d(runs.estimate[name]), np.atleast_2d(runs.ok[name])
    out = {}
    for label, mask in masks.items():
        out[label] = score(est[:, mask].ravel(), np.tile(runs.gt[mask], est.shape[0]), combination=name,
                           ok=ok[:, mask].ravel(), threshold_px=threshold_px)
    return out


def mean_differences(runs: Runs, name: str, reference: str, masks: Mapping[str, np.ndarray], *, n_resamples: int,
                     seed: int, level: float) -> dict[str, Interval]:
    """``name``'s mean error minus ``reference``'s on each mask's pairs, with its bootstrap interval at ``level``
    resampling that mask's places (``n_resamples`` resamples drawn with ``seed``: conf's ``score.bootstrap``)."""
    diff = runs.errors(name) - runs.errors(reference)  # (S, N)
    out = {}
    for label, mask in masks.items():
        weights = place_bootstrap_weights(n_places(runs, mask), n_resamples=n_resamples, seed=seed)
        out[label] = bootstrap_mean(diff[:, mask], np.asarray(runs.places)[mask], weights, level=level)
    return out


def paired_tests(runs: Runs, names, reference: str, masks: Mapping[str, np.ndarray], *, alpha: float,
                 alternative: str) -> dict[str, dict[str, PairedTest]]:
    """label -> combination -> the Wilcoxon signed-rank test of each of ``names`` against ``reference`` on the
    per-place mean errors of that mask's pairs (every seed's pairs of a place in its mean;
    :func:`landmarks.evaluate.inference.wilcoxon_tests`), Holm over ``names`` within each mask."""
    names = [n for n in names if n != reference]
    out = {}
    for label, mask in masks.items():
        places = np.asarray(runs.places)[mask]
        means = {n: place_means(runs.errors(n)[:, mask], places) for n in [reference, *names]}
        out[label] = wilcoxon_tests(means, reference, alpha=alpha, alternative=alternative, include=names)
    return out
