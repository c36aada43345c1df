"""What a repeat run achieved: errors along the taught path, per lap, at the end, and whether it stayed inside.

Errors are against the taught path (``TaughtPath.errors``): signed lateral distance to the nearest path point and
heading difference there. Laps are counted by odometric distance, as the robot counts them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from landmarks.navigation.path import TaughtPath
from landmarks.navigation.repeat import Trajectory


@dataclass(frozen=True)
class StepErrors:
    """Per step of a trajectory: lateral (m, + left), heading (rad, + left) error and lap index (0-based)."""

    lateral: np.ndarray
    heading: np.ndarray
    lap: np.ndarray


@dataclass(frozen=True)
class RunMetrics:
    """Summary of one repeat run (lengths in m, angles in degrees, times in s).

    lateral_rms, lateral_max: over the whole run. lateral_rms_per_lap: one value per lap started.
    heading_rms_deg. final_error_m: distance from the final pose to the taught point at the final odometric
    distance (the path's end, or its start after whole laps, for a run that finished).
    within_corridor: |lateral| never exceeded the corridor (and the run was not lost). lost: the run was
    aborted. distance_m: odometric distance driven.
    Sensor: n_measurements; rate_hz (measurements per second); latency_mean_s; undecided (fraction not ok);
    shift_error_median_px (|shift - heading-only truth| over the ok measurements: parallax counts as "error"
    here, so it is not zero for a perfect aligner).
    """

    lateral_rms: float
    lateral_max: float
    lateral_rms_per_lap: list[float]
    heading_rms_deg: float
    final_error_m: float
    within_corridor: bool
    lost: bool
    distance_m: float
    n_measurements: int
    rate_hz: float
    latency_mean_s: float
    undecided: float
    shift_error_median_px: float

    def to_dict(self) -> dict:
        return asdict(self)


def step_errors(traj: Trajectory, path: TaughtPath) -> StepErrors:
    lateral, heading, _ = path.errors(np.stack([traj.x, traj.y], axis=1), traj.heading)
    lap = np.floor(traj.s_odo / path.length + 1e-9).astype(np.int64)
    lap = np.clip(lap, 0, max(0, int(np.ceil(traj.s_odo[-1] / path.length - 1e-9)) - 1))
    return StepErrors(lateral, heading, lap)


def run_metrics(traj: Trajectory, path: TaughtPath, corridor_m: float) -> RunMetrics:
    """Summarise ``traj`` (a repeat of ``path``) with a corridor of ``corridor_m`` either side."""
    err = step_errors(traj, path)
    per_lap = [_rms(err.lateral[err.lap == k]) for k in range(int(err.lap.max()) + 1)]
    end = path.pose(traj.s_odo[-1])  # where the taught path is at the distance the robot believes it drove
    m = traj.measurements
    ok = m["ok"]
    duration = float(traj.t[-1]) if len(traj.t) > 1 else 0.0
    return RunMetrics(
        lateral_rms=_rms(err.lateral),
        lateral_max=float(np.max(np.abs(err.lateral))),
        lateral_rms_per_lap=per_lap,
        heading_rms_deg=float(np.degrees(_rms(err.heading))),
        final_error_m=float(np.hypot(traj.x[-1] - end[0], traj.y[-1] - end[1])),
        within_corridor=bool(np.all(np.abs(err.lateral) <= corridor_m)) and not traj.lost,
        lost=bool(traj.lost),
        distance_m=float(traj.s_odo[-1]),
        n_measurements=int(len(ok)),
        rate_hz=len(ok) / duration if duration > 0 else 0.0,
        latency_mean_s=float(np.mean(m["ready_t"] - m["t"])) if len(ok) else 0.0,
        undecided=float(1.0 - np.mean(ok)) if len(ok) else 0.0,
        shift_error_median_px=_median_abs((m["shift_px"] - m["gt_shift_px"])[ok]),
    )


def _median_abs(a: np.ndarray) -> float:
    return float(np.median(np.abs(a))) if len(a) else float("nan")


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a)))) if len(a) else float("nan")
