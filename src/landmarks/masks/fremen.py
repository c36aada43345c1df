"""FreMEn (Frequency Map Enhancement): a sparse spectral model of binary time series, vectorised over series.

For a series ``v(t)`` observed at times ``t`` (seconds), FreMEn of order ``o`` keeps the mean and the ``o`` most
prominent of a fixed set of candidate frequencies ``omega_k = 2 pi k / L``, ``k = 1 .. floor(L / S) + 1``, where
``L`` and ``S`` are the longest and shortest periods considered::

    gamma_0 = mean_t v(t)
    gamma_k = mean_t (v(t) - gamma_0) * exp(+j t omega_k)
    p(t)    = gamma_0 + 2 * sum_k |gamma_k| * cos(omega_k t - angle(gamma_k))      (clipped to [0, 1])

Sign: ``exp(+j t omega)`` as in the study's equation (3); with it, ``angle(gamma_k)`` is the phase ``phi`` of a
component ``cos(omega t - phi)``, matching the prediction formula above. A planted ``c + A cos(omega t - phi)``
sampled evenly over whole periods gives ``gamma_0 = c``, ``|gamma| = A / 2`` and phase ``phi``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

#: |gamma| below this counts as exactly 0, so that series with no periodic content (e.g. constant ones) select
#: their components by candidate order (longest period first) instead of by round-off noise.
_ZERO = 1e-12


@dataclass(frozen=True)
class FremenModel:
    """FreMEn models of ``n`` series, ``order`` components each, strongest first.

    gamma_0: (n,) means. amplitudes: (n, order) ``|gamma_k|``. phases: (n, order) ``angle(gamma_k)`` in
    radians. omegas: (n, order) angular frequencies in rad/s.
    """

    gamma_0: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray
    omegas: np.ndarray

    @property
    def periods(self) -> np.ndarray:
        """(n, order) periods ``2 pi / omega`` in seconds."""
        return 2 * np.pi / self.omegas

    def __len__(self) -> int:
        return len(self.gamma_0)


def candidate_omegas(longest_period: float, shortest_period: float) -> np.ndarray:
    """Angular frequencies ``2 pi k / L`` for ``k = 1 .. floor(L / S) + 1``."""
    if not (0 < shortest_period <= longest_period):
        raise ValueError(f"FreMEn needs 0 < shortest <= longest period, got {shortest_period}, {longest_period}")
    k = np.arange(1, int(np.floor(longest_period / shortest_period)) + 2)
    return 2 * np.pi * k / longest_period


def fit(
    times: np.ndarray,
    values: np.ndarray,
    longest_period: float = 86400.0,
    shortest_period: float = 3600.0,
    order: int = 2,
) -> FremenModel:
    """Fit FreMEn models to one or many series sampled at common times.

    Parameters
    ----------
    times : (T,) array_like
        Observation times in seconds (e.g. UNIX time).
    values : (T,) or (n, T) array_like
        The series (binary visibilities, or any values in [0, 1]); one per row.
    longest_period, shortest_period : float
        ``L`` and ``S`` in seconds; they set the candidate frequencies.
    order : int
        Number of components kept per series.

    Returns
    -------
    FremenModel
        With ``n`` rows (1 for a 1-D ``values``).
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    v = np.atleast_2d(np.asarray(values, dtype=np.float64))
    if v.shape[1] != len(t) or len(t) == 0:
        raise ValueError(f"FreMEn: {v.shape[1]} values per series for {len(t)} times")
    omegas = candidate_omegas(longest_period, shortest_period)
    if not 1 <= order <= len(omegas):
        raise ValueError(f"FreMEn order {order} not in 1..{len(omegas)} (the number of candidate frequencies)")

    gamma_0 = v.mean(axis=1)
    basis = np.exp(1j * np.outer(t, omegas))  # (T, K)
    gammas = (v - gamma_0[:, None]) @ basis / len(t)  # (n, K)
    strength = np.abs(gammas)
    strength[strength < _ZERO] = 0.0
    best = np.argsort(-strength, axis=1, kind="stable")[:, :order]  # ties: longer period first
    chosen = np.take_along_axis(gammas, best, axis=1)
    return FremenModel(
        gamma_0=gamma_0,
        amplitudes=np.take_along_axis(strength, best, axis=1),
        phases=np.where(np.abs(chosen) > 0, np.angle(chosen), 0.0),
        omegas=omegas[best],
    )


def predict(model: FremenModel, times: np.ndarray) -> np.ndarray:
    """Predicted probabilities, (n, T), clipped to [0, 1]."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    waves = np.cos(model.omegas[:, :, None] * t[None, None, :] - model.phases[:, :, None])  # (n, o, T)
    p = model.gamma_0[:, None] + 2 * np.einsum("no,not->nt", model.amplitudes, waves)
    return np.clip(p, 0.0, 1.0)


def parameter_table(model: FremenModel) -> pd.DataFrame:
    """One row per series: ``gamma_0`` and ``amplitude_k``, ``phase_k``, ``period_k`` for k = 1 .. order."""
    cols: dict[str, np.ndarray] = {"gamma_0": model.gamma_0}
    periods = model.periods
    for k in range(model.amplitudes.shape[1]):
        cols[f"amplitude_{k + 1}"] = model.amplitudes[:, k]
        cols[f"phase_{k + 1}"] = model.phases[:, k]
        cols[f"period_{k + 1}"] = periods[:, k]
    return pd.DataFrame(cols)
