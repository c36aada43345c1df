"""The repeat run: replay the taught commands by odometric distance, correct the heading from the sensor's shift.

Every control step of ``dt_s`` seconds the robot executes the taught command at its odometric distance plus the
visual correction it currently holds (odometry error applied, see ``odometry``). Measurements follow
``latency``: one starts at a step, takes the view at that pose, and its correction applies from ``start +
latency`` on and holds until the next one replaces it; the next starts when this one ends, at the camera rate at
most. The correction (BearNav's heading rule)::

    omega = omega_taught(s_odo) - gain * shift_px / px_per_rad

A positive shift (scene further right than in the map) means the robot is turned left of the map's heading, so
it turns right; ``gain`` (1/s) is the fraction of the measured heading error removed per second. An undecided
measurement (``ok`` False) clears the correction rather than keep a stale one.

With ``along_search = k`` the view is also compared with the k map images before and after; when another image
matches better (``score``), the odometric distance moves ``along_gain`` of the way to that image (BearNav's
along-path correction), and its shift steers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from landmarks.navigation.latency import DelayQueue, next_start
from landmarks.navigation.odometry import OdometryError, Slip, arc_step
from landmarks.navigation.path import wrap_angle
from landmarks.navigation.sensors import Frame, Measurement, Sensor
from landmarks.navigation.teach import RenderFn, Teach


@dataclass(frozen=True)
class RepeatSettings:
    """How the robot repeats.

    laps: times round a closed path (1 for an open path). dt_s: control step. camera_hz: the most
    measurements per second. gain: heading-correction gain (1/s). latency_s: None: each measurement's own
    ``seconds``; a number: that fixed latency for every measurement (reproducible runs).
    along_search, along_gain: the along-path correction (0: off). abort_m: a run whose lateral error exceeds
    this is lost and stops there. Those ``conf/navigate.yaml``'s ``repeat`` sets are required (no second value
    here); laps and latency are the run's (:func:`landmarks.navigation.experiment.navigate` sets them per run).
    """

    dt_s: float
    camera_hz: float
    gain: float
    along_search: int
    along_gain: float
    abort_m: float
    laps: int = 1
    latency_s: float | None = None


@dataclass(frozen=True)
class Trajectory:
    """A repeat run, per control step (index 0: the start pose): t (s from the run's start), s_odo (odometric
    distance), x, y, heading (true pose), correction (rad/s held during the step that ends there).
    measurements: arrays per measurement: t (start), ready_t, map_index, shift_px, gt_shift_px (heading-only
    truth against the used map image), ok, seconds (the sensor's compute time).
    lost: the run stopped because it left the abort corridor."""

    t: np.ndarray
    s_odo: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    correction: np.ndarray
    measurements: dict[str, np.ndarray]
    lost: bool
    start_time: float


@dataclass(frozen=True)
class _Correction:
    omega: float  # rad/s to add to the taught command
    ds: float  # m to add to the odometric distance, once


def correction_rate(shift_px: float, px_per_rad: float, gain: float) -> float:
    """Yaw rate (rad/s) to add for a measured shift: turned left (positive shift) -> turn right (negative)."""
    return -gain * shift_px / px_per_rad


def start_pose(teach: Teach, odometry: OdometryError) -> tuple[float, float, float]:
    """The path's first pose moved ``lateral_offset_m`` to the left and turned ``heading_offset_deg`` CCW."""
    x, y, h = (float(v) for v in teach.path.pose(0.0))
    nx, ny = teach.path.left_normal(0.0)
    d = odometry.lateral_offset_m
    return x + d * float(nx), y + d * float(ny), h + math.radians(odometry.heading_offset_deg)


def repeat(teach: Teach, sensor: Sensor, odometry: OdometryError, settings: RepeatSettings, start_time: float,
           px_per_rad: float, render: RenderFn | None = None,
           progress: Callable[[float], None] | None = None) -> Trajectory:
    """Repeat ``teach`` with ``sensor`` from UNIX ``start_time``; deterministic for fixed latency and seeds.

    render: ``render(pose, time, frame_key) -> image`` for sensors that need images (frame_key counts the
        measurements from 0, so the caller can seed image noise per frame). progress: called with the metres
        of odometric distance each step covers.
    """
    path = teach.path
    if settings.laps < 1 or (settings.laps > 1 and not path.closed):
        raise ValueError(f"laps must be 1 on an open path and >= 1 on a closed one, got {settings.laps}")
    if sensor.needs_images and render is None:
        raise ValueError(f"sensor {sensor.name!r} needs images: pass a render function")
    total = settings.laps * path.length if path.closed else path.length
    x, y, h = start_pose(teach, odometry)
    slip = Slip(odometry.slip_std, odometry.slip_tau_s, settings.dt_s, odometry.seed)
    queue, next_t, omega_corr = DelayQueue(), 0.0, 0.0
    k, t, s_odo = 0, 0.0, 0.0
    steps = [(t, s_odo, x, y, h, 0.0)]
    meas: list[tuple] = []
    lost = False
    while s_odo < total - 1e-9:
        for c in queue.pop_ready(t):
            omega_corr, s_odo = c.omega, s_odo + c.ds
        if t >= next_t - 1e-9:
            image = render((x, y, h), start_time + t, len(meas)) if sensor.needs_images else None
            index, m, ds, seconds = _observe(teach, sensor, s_odo, Frame((x, y, h), start_time + t, image),
                                             settings.along_search)
            latency = seconds if settings.latency_s is None else float(settings.latency_s)
            omega = correction_rate(m.shift_px, px_per_rad, settings.gain) if m.ok else 0.0
            queue.push(t + latency, _Correction(omega, settings.along_gain * ds))
            gt = float(wrap_angle(h - teach.maps[index].pose[2])) * px_per_rad
            meas.append((t, t + latency, index, m.shift_px, gt, m.ok, seconds))
            next_t = next_start(t, latency, settings.camera_hz)
        v, w = teach.commands(s_odo)
        e_v, e_w = slip.next()
        v_true = v * (1 + odometry.slip_bias_v + e_v)
        omega_true = (w + omega_corr) * (1 + e_w) + odometry.gyro_bias_rad_s
        x, y, h = arc_step(x, y, h, v_true, omega_true, settings.dt_s)
        s_odo += v * settings.dt_s  # the wheels count the commanded distance: slip is invisible to them
        k += 1
        t = k * settings.dt_s  # not a running sum: measurement times stay exact multiples of dt
        steps.append((t, s_odo, x, y, h, omega_corr))
        if progress is not None:
            progress(v * settings.dt_s)
        if abs(float(path.errors([(x, y)], [h])[0][0])) > settings.abort_m:
            lost = True
            break
    return _trajectory(steps, meas, lost, start_time)


def _observe(teach: Teach, sensor: Sensor, s_odo: float, frame: Frame,
             search: int) -> tuple[int, Measurement, float, float]:
    """Compare the view with the map image at ``s_odo`` (and ``search`` neighbours each side).

    Returns (index of the image used, its measurement, along-path offset of that image from the nearest one in
    metres, total sensor seconds). Ties in score go to the nearest image, so a sensor without scores never
    moves the odometric distance."""
    base = teach.map_index(s_odo)
    candidates = dict.fromkeys(teach.map_index(s_odo, k) for k in sorted(range(-search, search + 1), key=abs))
    results = [(i, sensor.measure(i, frame)) for i in candidates]
    seconds = sum(m.seconds for _, m in results)
    index, best = max(results, key=lambda r: (r[1].ok, r[1].score))  # max keeps the first (nearest) of ties
    ds = teach.maps[index].s - teach.maps[base].s
    if teach.path.closed:
        length = teach.path.length
        ds = (ds + length / 2) % length - length / 2  # across the seam: image 0 is just after the last one
    return index, best, ds, seconds


def _trajectory(steps: list[tuple], meas: list[tuple], lost: bool, start_time: float) -> Trajectory:
    t, s_odo, x, y, h, corr = (np.array(c, dtype=np.float64) for c in zip(*steps))
    names = ("t", "ready_t", "map_index", "shift_px", "gt_shift_px", "ok", "seconds")
    types = (np.float64, np.float64, np.int64, np.float64, np.float64, bool, np.float64)
    columns = list(zip(*meas)) if meas else [()] * len(names)
    measurements = {n: np.array(c, dtype=d) for n, c, d in zip(names, columns, types)}
    return Trajectory(t, s_odo, x, y, h, corr, measurements, lost, start_time)
