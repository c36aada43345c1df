"""How the repeating robot really moves when it executes a command: gyro bias, wheel slip, exact arc steps.

The robot believes it moves as commanded and measures its travelled distance from the wheels (the odometric
distance, by which it replays the taught commands). The ground truth differs:

    v_true     = v_cmd     * (1 + slip_bias_v + e_v(t))
    omega_true = omega_cmd * (1 + e_w(t)) + gyro_bias

e_v and e_w are wheel slip: first-order Gauss-Markov processes (std ``slip_std``, correlation time
``slip_tau_s``), because slip persists over a patch of ground rather than changing every control step;
``slip_bias_v`` is its systematic part (a soft surface, a wrong wheel radius), the one that makes the odometric
distance run away from the true one. The gyro bias is why heading drifts without visual correction:
uncorrected, the heading error grows as ``bias * t``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OdometryError:
    """The injected odometry error of a repeat run (all zero: a perfect robot). Every error is required, as
    ``conf/navigate.yaml``'s ``odometry`` sets it; the seed is the condition's (the experiment sets it).

    gyro_bias_rad_s: constant error of the executed yaw rate (positive: the robot turns left of its command).
    slip_std, slip_tau_s: wheel slip, a multiplicative error on v and on omega (see the module docstring).
    slip_bias_v: systematic multiplicative error on v (-0.02: the robot covers 2 % less than its wheels count).
    lateral_offset_m, heading_offset_deg: the start pose's offset from the path's start (left / CCW positive).
    seed: seed of the slip processes.
    """

    gyro_bias_rad_s: float
    slip_std: float
    slip_tau_s: float
    slip_bias_v: float
    lateral_offset_m: float
    heading_offset_deg: float
    seed: int = 0


class Slip:
    """Two independent AR(1) processes (e_v, e_w) sampled every ``dt`` seconds, stationary from the start."""

    def __init__(self, std: float, tau_s: float, dt: float, seed: int) -> None:
        if std < 0 or tau_s <= 0 or dt <= 0:
            raise ValueError("slip std must be >= 0, tau_s and dt > 0")
        self._phi = math.exp(-dt / tau_s)
        self._innovation = std * math.sqrt(1.0 - self._phi**2)
        self._rng = np.random.default_rng([seed, 0x511F])
        self._state = std * self._rng.standard_normal(2)

    def next(self) -> tuple[float, float]:
        """(e_v, e_w) for the next step."""
        self._state = self._phi * self._state + self._innovation * self._rng.standard_normal(2)
        return float(self._state[0]), float(self._state[1])


def arc_step(x: float, y: float, heading: float, v: float, omega: float, dt: float) -> tuple[float, float, float]:
    """Pose after driving at constant (v, omega) for ``dt`` seconds: the exact circular arc (a straight line when
    omega is ~0), so step size adds no integration error of its own."""
    dh = omega * dt
    if abs(dh) < 1e-9:
        return x + v * dt * math.cos(heading), y + v * dt * math.sin(heading), heading
    r = v / omega
    return (x + r * (math.sin(heading + dh) - math.sin(heading)),
            y - r * (math.cos(heading + dh) - math.cos(heading)), heading + dh)
