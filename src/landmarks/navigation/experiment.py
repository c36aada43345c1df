"""The navigation experiment: teach a route of a simulated world once, repeat it under every condition with every
combination's sensor, each correcting its heading from its own measurements; the runs, their steps and tracks.

Images: rendered at the camera's size and pyrDown'd to the evaluation size (``pyramid_levels``), as the pipeline
does, or (``direct_render``) rendered at the evaluation size. Sensor noise, odometry error and start offset are
seeded by (seed, condition, frame), so every combination of a condition sees the same world: a paired comparison.

Cost model (wall time; 2 shared cores): each measurement renders one 640x320 view (docs/world.md measures the
renderer) and runs the sensor (SIFT: docs/sift_speed.md; a landmark method, mostly the network: docs/benchmarks.md;
the run's own seconds per pair: ``results/<dataset>/timing.md``); each landmark method also detects the map images
it uses (~40 of 60, once). Frames per run = laps x 60 m x camera_hz / speed_mps. The defaults (1 m/s, a view every
2 m, 3 laps in the afternoon + 1 at night: 120 frames a run) take about frames x (render + sensor) per combination,
plus the map's detections for a landmark one; a loaded machine is slower, since every second of sensor time is a
real second. With fixed latencies (``combinations.latencies``)
the trajectories are the same on any machine with the same detector precision; with measured ones (None) a run
depends on the machine's speed and load, as a robot's would.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from datetime import datetime, timezone

import numpy as np
import pandas as pd
from tqdm import tqdm

from landmarks.data.records import DataError
from landmarks.data.rectify import pyramid_down, pyramid_size
from landmarks.data.synthetic import Camera, Pose, World, render
from landmarks.navigation.metrics import run_metrics, step_errors
from landmarks.navigation.odometry import OdometryError
from landmarks.navigation.path import TaughtPath
from landmarks.navigation.repeat import RepeatSettings, Trajectory, repeat
from landmarks.navigation.route_map import Detector, RouteMap
from landmarks.navigation.sensors import AlignerSensor, Frame, NoCorrection, PerfectSensor, Sensor
from landmarks.navigation.teach import RenderFn, Teach, teach

REFERENCES = ("perfect", "none")  # the upper bound (exact shifts) and odometry only: no aligner


@dataclass(frozen=True)
class Condition:
    """One repeat: its name, UNIX start time and laps (an open path is driven once); ``teach_time``: the UNIX time
    of the teach run it repeats (None: the settings' ``teach_time``), e.g. a dawn repeat of a night teach."""

    name: str
    time: float
    laps: int
    teach_time: float | None = None


@dataclass(frozen=True)
class NavigationSettings:
    """Everything the experiment depends on besides the world and the sensors (times in UNIX seconds).

    repeat: the repeat's settings; each run sets its laps and latency. odometry: its seed is set per condition.
    path_length_m: None: the whole route (a closed loop stays closed). perfect_depth_m: the perfect sensor's
    landmark depth. pyramid_levels: levels from the camera's size down to the evaluation size.
    """

    teach_time: float
    conditions: tuple[Condition, ...]
    repeat: RepeatSettings
    odometry: OdometryError
    speed_mps: float
    map_spacing_m: float
    path_start_m: float
    path_length_m: float | None
    corridor_m: float
    perfect_depth_m: float
    direct_render: bool
    pyramid_levels: int
    seed: int


@dataclass
class NavigationRun:
    """What the experiment gives its report: the path, the evaluation camera, the map's size, per run (combination,
    condition, laps, start time, metrics), every control step, the tracks (condition -> combination -> (x, y)) and
    the lateral RMS per lap of multi-lap conditions."""

    path: TaughtPath
    camera: Camera
    n_map_images: int
    runs: list[dict]
    steps: pd.DataFrame
    tracks: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]
    per_lap: dict[str, dict[str, list]]


def parse_time(value, key: str = "navigate") -> float:
    """UNIX seconds from a number or an ISO 8601 string (no zone: UTC); ``key`` names the setting in the error."""
    if isinstance(value, (int, float)):
        return float(value)
    try:
        dt = datetime.fromisoformat(str(value))
    except ValueError:
        raise DataError(f"{key}={value!r}: not an ISO 8601 time or UNIX seconds, e.g. 2026-06-21T12:00") from None
    return (dt if dt.tzinfo else dt.replace(tzinfo=timezone.utc)).timestamp()


def driven_conditions(conditions: Sequence[Condition], closed: bool) -> list[Condition]:
    """The conditions as driven: names unique, an open path once."""
    names = [c.name for c in conditions]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise DataError(f"navigate.conditions: names must be unique, {', '.join(map(repr, twice))} is given twice")
    out = []
    for c in conditions:
        if c.laps > 1 and not closed:
            print(f"note: condition {c.name}: an open path is driven once, not {c.laps} laps")
            c = replace(c, laps=1)
        out.append(c)
    return out


def eval_camera(camera: Camera, levels: int) -> Camera:
    """The camera at the evaluation size (the pipeline's one pyramid)."""
    w, h = pyramid_size(camera.width, camera.height, levels)
    return Camera(w, h, camera.hfov_deg, camera.height_m)


def make_render(world: World, camera: Camera, levels: int, direct: bool, seed: int, tag: str) -> RenderFn:
    """``render(pose, time, key)`` -> the evaluation-size view; sensor noise seeded by (seed, tag, key), so every
    combination sees the same noise in its k-th frame of a condition."""
    small = eval_camera(camera, levels)

    def _render(pose, t, key):
        noise_seed = zlib.crc32(f"{seed}/{tag}/{key}".encode())
        if direct:
            return render(world, Pose(*pose), t, small, noise_seed)[0]
        return pyramid_down(render(world, Pose(*pose), t, camera, noise_seed)[0], levels)

    return _render


def build_sensors(names: Sequence[str], aligners: Mapping[str, Callable], detectors: Mapping[str, Detector],
                  px_per_rad: float, perfect_depth_m: float) -> dict[str, Sensor]:
    """Each combination's sensor: the references by name, ``<method>-<aligner>`` from ``aligners[name]`` and, for
    an aligner that uses detections, ``detectors[method]``; one teach-time map per detector, shared by its aligners."""
    maps = {method: RouteMap({}, detector=detector) for method, detector in detectors.items()}
    sensors: dict[str, Sensor] = {}
    for name in names:
        if name == "perfect":
            sensors[name] = PerfectSensor(px_per_rad, perfect_depth_m, name=name)
        elif name == "none":
            sensors[name] = NoCorrection(name=name)
        elif getattr(aligners[name], "uses_detections", False):
            method = name.split("-", 1)[0]
            sensors[name] = AlignerSensor(aligners[name], detectors[method], name=name, teach_map=maps[method])
        else:
            sensors[name] = AlignerSensor(aligners[name], name=name)
    return sensors


def teach_sensors(settings: NavigationSettings, world: World, camera: Camera, path: TaughtPath,
                  sensors: Mapping[str, Sensor], teach_time: float | None = None) -> Teach:
    """The teach run at ``teach_time`` (None: the settings' own; map images only if some sensor needs them); every
    sensor taught and warmed up."""
    s = settings
    at = s.teach_time if teach_time is None else teach_time
    needs_images = any(sensor.needs_images for sensor in sensors.values())
    tag = "teach" if at == s.teach_time else f"teach@{at:.0f}"  # the default teach keeps its noise seeds
    render_fn = make_render(world, camera, s.pyramid_levels, s.direct_render, s.seed, tag)
    taught = teach(path, s.speed_mps, s.map_spacing_m, at, render_fn if needs_images else None)
    for sensor in sensors.values():
        sensor.teach(taught.maps)
        if sensor.needs_images:  # the first network call is slow: keep it out of every run's measured latency
            sensor.measure(0, Frame(taught.maps[0].pose, taught.maps[0].time, taught.maps[0].image))
    return taught


def step_frame(run: str, combination: str, condition: str, traj: Trajectory, path: TaughtPath) -> pd.DataFrame:
    """One row per control step; measurement columns are filled at the steps where a measurement started."""
    err = step_errors(traj, path)
    n = len(traj.t)
    m = traj.measurements
    at = np.searchsorted(traj.t, m["t"] - 1e-9)
    measured, ok = np.zeros(n, bool), np.zeros(n, bool)
    measured[at], ok[at] = True, m["ok"]
    cols = {}
    for column, values in (("shift_px", m["shift_px"]), ("gt_shift_px", m["gt_shift_px"]),
                           ("latency_s", m["ready_t"] - m["t"])):
        cols[column] = np.full(n, np.nan)
        cols[column][at] = values
    return pd.DataFrame({
        "run": run, "combination": combination, "condition": condition, "t": traj.t, "s_odo": traj.s_odo,
        "lap": err.lap + 1, "x": traj.x, "y": traj.y, "heading": traj.heading, "lateral_error": err.lateral,
        "heading_error_deg": np.degrees(err.heading), "correction": traj.correction, "measured": measured, "ok": ok,
        **cols,
    })


def teach_groups(conditions: Sequence[Condition], default_teach: float) -> list[tuple[float, list[Condition]]]:
    """The conditions grouped by the teach run they repeat, in order of first use: each teach is driven once."""
    groups: dict[float, list[Condition]] = {}
    for c in conditions:
        groups.setdefault(default_teach if c.teach_time is None else c.teach_time, []).append(c)
    return list(groups.items())


@dataclass
class Drive:
    """One combination's share of a navigation run: its run under every driven condition, in their order (runs,
    steps and tracks keyed by condition; per_lap for multi-lap conditions). A drive depends only on the world, the
    settings, its own sensor and its latency, so a drive of an unchanged combination can be kept from an earlier
    run (the navigate stage's per-drive cache)."""

    name: str
    n_map_images: int
    runs: dict[str, dict]
    steps: dict[str, pd.DataFrame]
    tracks: dict[str, tuple[np.ndarray, np.ndarray]]
    per_lap: dict[str, list]


def navigate(world: World, camera: Camera, settings: NavigationSettings, names: Sequence[str],
             aligners: Mapping[str, Callable], detectors: Mapping[str, Detector],
             latency: Mapping[str, float | None], done: Mapping[str, Drive] | None = None,
             on_drive: Callable[[Drive], None] | None = None) -> NavigationRun:
    """Teach ``world``'s route with ``camera``, then drive every combination of ``names`` under every condition
    (each repeating its own teach run: the settings' ``teach_time`` unless the condition names another).

    aligners: ``<method>-<aligner>`` -> aligner, for every name but the references and those in ``done``;
    detectors: mask method -> detector, for the aligners that use detections; latency: name -> seconds, or None
    (each measurement's own). done: drives kept from an earlier run of the same inputs (not driven again; the
    result is the same as driving them); on_drive: called with each new drive once it is complete."""
    s, done = settings, dict(done or {})
    path = TaughtPath.from_route(world.route, s.path_start_m, s.path_length_m)
    conditions = driven_conditions(s.conditions, path.closed)
    small = eval_camera(camera, s.pyramid_levels)
    todo = [name for name in names if name not in done]
    sensors = build_sensors(todo, aligners, detectors, small.px_per_rad, s.perfect_depth_m)
    drives = {name: Drive(name, 0, {}, {}, {}, {}) for name in todo}
    total_m = sum(c.laps * path.length for c in conditions) * len(sensors)
    with tqdm(total=total_m, unit="m", desc="navigate", leave=False, disable=not sensors) as bar:
        for teach_time, group in teach_groups(conditions, s.teach_time) if sensors else ():
            taught = teach_sensors(s, world, camera, path, sensors, teach_time)
            for cond in group:
                odometry = replace(s.odometry, seed=zlib.crc32(f"{s.seed}/{cond.name}/odometry".encode()))
                render_fn = make_render(world, camera, s.pyramid_levels, s.direct_render, s.seed, cond.name)
                for name, sensor in sensors.items():
                    bar.set_postfix_str(f"{cond.name} {name}")
                    run_settings = replace(s.repeat, laps=cond.laps, latency_s=latency[name])
                    traj = repeat(taught, sensor, odometry, run_settings, cond.time, small.px_per_rad,
                                  render_fn if sensor.needs_images else None, progress=bar.update)
                    bar.update(max(0.0, cond.laps * path.length - traj.s_odo[-1]))  # a lost run's remaining metres
                    metrics = run_metrics(traj, path, s.corridor_m).to_dict()
                    run_name = f"{cond.name}/{name}"
                    drive = drives[name]
                    drive.n_map_images = len(taught.maps)
                    drive.runs[cond.name] = {"run": run_name, "combination": name, "condition": cond.name,
                                             "laps": cond.laps, "start_time": cond.time,
                                             "teach_time": taught.start_time, "metrics": metrics}
                    drive.steps[cond.name] = step_frame(run_name, name, cond.name, traj, path)
                    drive.tracks[cond.name] = (traj.x, traj.y)
                    if cond.laps > 1:
                        drive.per_lap[cond.name] = metrics["lateral_rms_per_lap"]
                    if on_drive is not None and len(drive.runs) == len(conditions):
                        on_drive(drive)
    order = [cond.name for _, group in teach_groups(conditions, s.teach_time) for cond in group]
    return combine(path, small, order, [{**done, **drives}[name] for name in names])


def combine(path: TaughtPath, camera: Camera, order: Sequence[str], drives: Sequence[Drive]) -> NavigationRun:
    """The navigation run of these drives in the order the experiment drives them: condition by condition (``order``:
    their names, teach by teach), and within a condition the drives in order."""
    runs, frames, tracks, per_lap = [], [], {}, {}
    for cond in order:
        for drive in drives:
            runs.append(drive.runs[cond])
            frames.append(drive.steps[cond])
            tracks.setdefault(cond, {})[drive.name] = drive.tracks[cond]
            if cond in drive.per_lap:
                per_lap.setdefault(cond, {})[drive.name] = drive.per_lap[cond]
    n_maps = max((drive.n_map_images for drive in drives), default=0)
    return NavigationRun(path, camera, n_maps, runs, pd.concat(frames, ignore_index=True), tracks, per_lap)
