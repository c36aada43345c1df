"""Stage `navigate`: teach and repeat in the synthetic world; does a robot get home with these landmarks?

``python -m stages.navigate dataset=synthetic [navigate.combinations=[perfect,none,none-sift]]``. Teaches the
dataset's own route (its world and camera, from the dataset config's loader) at ``navigate.teach_time``, then
repeats it under every condition of ``conf/navigate.yaml`` with every combination, each correcting its heading
from its own measurements (``landmarks.navigation``). Writes ``<results>/<dataset>/navigation/``: summary.json
(settings, per run: combination, condition, metrics), trajectories.csv (per control step), trajectories.png
(top view with the corridor), convergence.png (lateral RMS per lap) and table.md.

Combinations: ``perfect`` and ``none`` (references), ``<method>-<aligner>`` (``none-sift``: the SIFT baseline;
a landmark aligner uses ``models/<method>/fold<k>.pt`` live), ``representatives`` (stats.json) and
``best-fused`` (scores.json). Images: rendered at the dataset's size and pyrDown'd to the evaluation size.

Cost model (wall time; 2 shared cores): each measurement renders one 640x320 view (~55 ms) and runs the sensor
(SIFT ~0.1-0.25 s a pair; a landmark method ~0.3-0.5 s, mostly the network, on an idle machine); each landmark
method also detects the map images it uses (~40 of 60, once). Frames per run = laps x 60 m x camera_hz /
speed_mps. The defaults (1 m/s, a view every 2 m, 3 laps in the afternoon + 1 at night: 120 frames a run) take
~50 s for perfect, none and SIFT together, and ~75 s per landmark combination at those costs; a loaded machine
is slower, since every second of sensor time is a real second. The default, ``navigate.repeat.latency_s=fixed``,
takes each combination's latency from ``navigate.latencies`` (set once from measured runs), so the trajectories
are the same on any machine with the same detector precision; ``=measured`` uses each frame's measured compute
time (a run then depends on the machine's speed and load, as a robot's would), ``=<seconds>`` one value for all,
``=scores`` each combination's seconds per pair from scores.json. The report header records the detector
precision, device, commit and configuration hash.
"""

from __future__ import annotations

import io
import json
import math
import time
import zlib
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from landmarks.artifacts import Layout, require
from landmarks.artifacts.atomic import (
    atomic_dir,
    write_bytes_atomic,
    write_csv_atomic,
    write_json_atomic,
    write_text_atomic,
)
from landmarks.data.rectify import pyramid_down
from landmarks.data.synthetic import Camera, Pose, render
from landmarks.evaluate.html import markdown_to_html
from landmarks.evaluate.tables import to_markdown
from landmarks.navigation import (
    AlignerSensor,
    Frame,
    NoCorrection,
    OdometryError,
    PerfectSensor,
    RepeatSettings,
    TaughtPath,
    plot_convergence,
    plot_trajectories,
    repeat,
    run_metrics,
    step_errors,
    teach,
)
from stages.cli import StageError, git_revision, layout_of, params_hash, stage_main

NAV_DIR = "navigation"
REFERENCES = ("perfect", "none")


NAVIGATION_FIGURES = ("trajectories.png", "convergence.png")


def navigation_report(summary: dict, table: str) -> list[str]:
    """Markdown lines of this stage's report: the settings, the table of runs and the figures (relative links)."""
    s = summary["settings"]
    odo, rep = s["odometry"], s["repeat"]
    conditions = ", ".join(f"{c['name']} ({c['time']}, {c.get('laps', 1)} lap{'s' if c.get('laps', 1) > 1 else ''})"
                           for c in s["conditions"])
    per = summary.get("latencies", {})
    if rep["latency_s"] in (None, "measured"):
        latency = "measured per frame"
    elif rep["latency_s"] in ("fixed", "scores"):
        latency = f"{rep['latency_s']} per combination (" + ", ".join(f"{k} {v:g} s" for k, v in per.items()) + ")"
    else:
        latency = f"fixed {float(rep['latency_s']):g} s"
    prov = summary.get("provenance", {})
    lines = [
        "# Navigation in simulation: does the robot get home?",
        "",
        f"Taught at {s['teach_time']} along the {s['path_length_m']:.0f} m {'loop' if s['closed'] else 'path'} at "
        f"{s['speed_mps']:g} m/s, a map image every {s['map_spacing_m']:g} m; repeated at: {conditions}.",
        f"- odometry error: gyro bias {odo['gyro_bias_rad_s']:g} rad/s, wheel slip {odo['slip_std']:g} "
        f"(correlation {odo['slip_tau_s']:g} s), start {odo['lateral_offset_m']:g} m left and "
        f"{odo['heading_offset_deg']:g} deg off",
        f"- correction: omega -= {rep['gain']:g} x shift / px_per_rad, at most {rep['camera_hz']:g} measurements "
        f"per second, latency {latency}; corridor ±{s['corridor_m']:g} m, a run beyond {rep['abort_m']:g} m is lost",
        f"- perfect: the exact shift of a landmark {s['perfect_depth_m']:g} m ahead; none: odometry only",
        f"- detector precision: {prov.get('precision', 'n/a')} (infer.precision {prov.get('precision_setting', 'n/a')}), "
        f"device: {prov.get('device', 'n/a')}, commit: {prov.get('commit', 'n/a')}, "
        f"config hash: {prov.get('config_hash', 'n/a')}",
        "",
    ]
    lines += [table.rstrip("\n"), ""]
    for name in NAVIGATION_FIGURES:
        lines += [f"![navigation {name[:-4]}]({name})", ""]
    return lines


def navigation_dir(layout: Layout) -> Path:
    return layout.root / NAV_DIR


@dataclass(frozen=True)
class Condition:
    name: str
    time: float  # UNIX seconds of the repeat's start
    laps: int


def parse_time(value) -> float:
    """UNIX seconds from a number or an ISO 8601 string (no zone: UTC)."""
    if isinstance(value, (int, float)):
        return float(value)
    try:
        dt = datetime.fromisoformat(str(value))
    except ValueError:
        raise StageError(f"navigate: {value!r} is not an ISO 8601 time or UNIX seconds") from None
    return (dt if dt.tzinfo else dt.replace(tzinfo=timezone.utc)).timestamp()


def conditions_of(cfg: DictConfig, closed: bool) -> list[Condition]:
    out = []
    for c in cfg.navigate.conditions:
        laps = int(c.get("laps", 1))
        if laps > 1 and not closed:
            print(f"note: condition {c.name}: an open path is driven once, not {laps} laps")
            laps = 1
        out.append(Condition(str(c.name), parse_time(c.time), laps))
    if len({c.name for c in out}) != len(out):
        raise StageError("navigate.conditions: names must be unique")
    return out


# ---- which combinations -------------------------------------------------------------------------------------


def _read_json(path: Path, produced_by: str) -> dict:
    if not path.is_file():
        raise StageError(f"{path}: missing; run `{produced_by}` first (navigate reads it to pick combinations)")
    return json.loads(path.read_text())


def representatives(layout: Layout) -> list[str]:
    return list(_read_json(layout.root / "stats.json", "python -m stages.report")["representatives"])


def best_fused(layout: Layout, reps: list[str], baseline_method: str) -> str | None:
    """``<m>-fused`` for the mask method m whose representative scores the highest auc_at_threshold."""
    scores = _read_json(layout.scores, "python -m stages.score")
    landmark = [r for r in reps if r.split("-", 1)[0] != baseline_method and r in scores]
    if not landmark:
        return None
    best = max(landmark, key=lambda r: (scores[r]["auc_at_threshold"], scores[r]["f_at_threshold"]))
    return f"{best.split('-', 1)[0]}-fused"


def resolve_combinations(cfg: DictConfig, layout: Layout) -> list[str]:
    """The configured names with ``representatives`` and ``best-fused`` expanded, duplicates dropped."""
    baseline = cfg.pipeline.baseline.method
    names: list[str] = []
    for name in cfg.navigate.combinations:
        if name == "representatives":
            names += representatives(layout)
        elif name == "best-fused":
            fused = best_fused(layout, representatives(layout), baseline)
            if fused is None:
                print("note: best-fused: no mask method among the representatives; skipped")
            else:
                names.append(fused)
        elif name in REFERENCES or "-" in name:
            names.append(str(name))
        else:
            raise StageError(f"navigate.combinations: {name!r} is not perfect, none, <method>-<aligner>, "
                             "representatives or best-fused")
    return list(dict.fromkeys(names))


def fixed_latencies(table, names: list[str]) -> dict[str, float]:
    """``navigate.latencies``: a combination's own entry, else ``sift`` for the SIFT-only combinations
    (``none-*``), ``landmark`` for the others; the references (perfect, none) 0."""
    out = {}
    for name in names:
        if name in table:
            out[name] = float(table[name])
        elif name in REFERENCES:
            out[name] = 0.0
        else:
            out[name] = float(table["sift"] if name.startswith("none-") else table["landmark"])
    return out


def provenance(cfg: DictConfig) -> dict:
    """What the trajectories depend on besides the config: the detector precision actually used, the device, the
    code's commit and the configuration's hash."""
    import platform

    from landmarks.detect.precision import resolve_precision

    return {"precision": resolve_precision(str(cfg.infer.precision), "cpu"),
            "precision_setting": str(cfg.infer.precision),
            "device": f"cpu ({platform.processor() or platform.machine()})",
            "commit": git_revision(), "config_hash": params_hash(cfg)}


def latencies(cfg: DictConfig, layout: Layout, names: list[str]) -> dict[str, float | None]:
    """Each combination's latency setting: None (measured live), the configured seconds, or, with
    ``latency_s: scores``, the align stage's mean seconds per pair of that combination (reproducible, and still
    the study's penalty of a slow method; the references get 0)."""
    value = cfg.navigate.repeat.latency_s
    if value is None or value == "measured":
        return dict.fromkeys(names)
    if value == "fixed":
        return fixed_latencies(cfg.navigate.latencies, names)
    if value != "scores":
        return dict.fromkeys(names, float(value))
    scores = _read_json(layout.scores, "python -m stages.score")
    out = {}
    for name in names:
        if name not in REFERENCES and name not in scores:
            raise StageError(f"{layout.scores}: no timing for {name!r} (navigate.repeat.latency_s=scores)")
        out[name] = 0.0 if name in REFERENCES else float(scores[name]["total_s"])
    return out


# ---- sensors ---------------------------------------------------------------------------------------------------


class SensorBuilder:
    """Builds each combination's sensor once; detectors and map detections are shared per mask method."""

    def __init__(self, cfg: DictConfig, layout: Layout, px_per_rad: float) -> None:
        self.cfg, self.layout, self.px_per_rad = cfg, layout, px_per_rad
        self._detectors: dict[str, object] = {}
        self._map_caches: dict[str, dict] = {}

    def build(self, name: str):
        if name == "perfect":
            return PerfectSensor(self.px_per_rad, float(self.cfg.navigate.perfect_depth_m), name=name)
        if name == "none":
            return NoCorrection(name=name)
        from landmarks.artifacts import Combination
        from stages.align import build_aligner
        from stages.cli import uses_detections

        method, aligner_name = name.split("-", 1)
        try:
            aligner, aligner_cfg = build_aligner(self.cfg, Combination(method, aligner_name))
        except StageError:
            raise
        except Exception as exc:  # a missing or broken aligner config: Hydra's message, on one line
            raise StageError(f"{name}: cannot build aligner {aligner_name!r} ({str(exc).splitlines()[0]})") from None
        if not uses_detections(aligner_cfg):
            return AlignerSensor(aligner, name=name)
        if method == self.cfg.pipeline.baseline.method:
            raise StageError(f"{name}: aligner {aligner_name!r} needs detections; pair it with a mask method")
        return AlignerSensor(aligner, self._detector(method), name=name,
                             map_cache=self._map_caches.setdefault(method, {}))

    def _detector(self, method: str):
        if method not in self._detectors:
            path = require(self.layout.model_of(method) / f"fold{int(self.cfg.navigate.fold)}.pt",
                           "python -m stages.train")  # before importing torch: a missing model fails fast
            import torch

            from functools import partial

            from landmarks.detect.detector import DetectorSpec, load_detector
            from landmarks.detect.infer import detect
            from stages.cli import resolve_path

            torch.set_num_threads(int(self.cfg.infer.threads))
            weights = self.cfg.model.get("weights")  # the detector built as the infer stage builds it
            model = load_detector(DetectorSpec(partial(instantiate, self.cfg.model.builder, _convert_="all"),
                                               resolve_path(weights) if weights else None, int(self.cfg.seed)), path)
            inf = self.cfg.infer
            self._detectors[method] = lambda image: detect(model, [image], min_score=inf.min_score,
                                                          max_area_fraction=inf.max_area_fraction,
                                                          mask_threshold=inf.mask_threshold,
                                                          precision=inf.precision)[0]
        return self._detectors[method]


# ---- the world and its images ----------------------------------------------------------------------------------


def simulated_world(cfg: DictConfig):
    """(world, camera) of the configured dataset, built by its own loader so that it is the world it renders."""
    ds = instantiate(cfg.dataset.loader)
    if "world" not in ds.meta or "camera" not in ds.meta:
        raise StageError(f"dataset {cfg.dataset.name!r} is not simulated: navigate needs dataset=synthetic")
    return ds.meta["world"], ds.meta["camera"]


def eval_camera(camera: Camera, levels: int) -> Camera:
    """The camera at the evaluation size (pyrDown rounds odd sizes up)."""
    w, h = camera.width, camera.height
    for _ in range(levels):
        w, h = (w + 1) // 2, (h + 1) // 2
    return Camera(w, h, camera.hfov_deg, camera.height_m)


def make_render(world, camera: Camera, levels: int, direct: bool, seed: int, tag: str):
    """``render(pose, time, key)`` -> the evaluation-size view; sensor noise seeded by (seed, tag, key), so every
    combination sees the same noise in its k-th frame of a condition."""
    small = eval_camera(camera, levels)

    def _render(pose, t, key):
        noise_seed = zlib.crc32(f"{seed}/{tag}/{key}".encode())
        if direct:
            return render(world, Pose(*pose), t, small, noise_seed)[0]
        return pyramid_down(render(world, Pose(*pose), t, camera, noise_seed)[0], levels)

    return _render


# ---- outputs ---------------------------------------------------------------------------------------------------


def _finite(obj):
    """JSON-safe copy: NaN and infinities become None (summary.json is strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def trajectory_frame(run: str, combination: str, condition: str, traj, path: TaughtPath) -> pd.DataFrame:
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


def summary_table(runs: list[dict]) -> pd.DataFrame:
    rows = []
    for r in runs:
        m = r["metrics"]
        rows.append({
            "run": r["run"], "laps": r["laps"], "lateral RMS (m)": m["lateral_rms"],
            "max |lateral| (m)": m["lateral_max"],
            "RMS per lap (m)": " / ".join("n/a" if v is None else f"{v:.3f}" for v in m["lateral_rms_per_lap"]),
            "heading RMS (deg)": m["heading_rms_deg"], "final error (m)": m["final_error_m"],
            "in corridor": m["within_corridor"], "lost": m["lost"], "rate (Hz)": m["rate_hz"],
            "latency (s)": m["latency_mean_s"], "undecided": m["undecided"],
            "shift err (px)": m["shift_error_median_px"],
        })
    return pd.DataFrame(rows)


def figure_png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


# ---- the stage ---------------------------------------------------------------------------------------------------


def teach_sensors(cfg: DictConfig, world, camera: Camera, path: TaughtPath, sensors: dict):
    """The teach run (map images only if some sensor needs them); every sensor taught and warmed up."""
    nav, levels = cfg.navigate, int(cfg.rectify.pyramid_levels)
    needs_images = any(s.needs_images for s in sensors.values())
    render_fn = make_render(world, camera, levels, nav.render == "direct", int(cfg.seed), "teach")
    taught = teach(path, float(nav.speed_mps), float(nav.map_spacing_m), parse_time(nav.teach_time),
                   render_fn if needs_images else None)
    for sensor in sensors.values():
        sensor.teach(taught.maps)
        if sensor.needs_images:  # the first network call is slow: keep it out of every run's measured latency
            sensor.measure(0, Frame(taught.maps[0].pose, taught.maps[0].time, taught.maps[0].image))
    return taught


def drive(cfg: DictConfig, world, camera: Camera, taught, conditions: list[Condition], sensors: dict,
          latency: dict) -> tuple[list[dict], list[pd.DataFrame], dict, dict]:
    """Every combination under every condition: (runs with metrics, step frames, tracks, per-lap RMS)."""
    nav, levels, path = cfg.navigate, int(cfg.rectify.pyramid_levels), taught.path
    px_per_rad = eval_camera(camera, levels).px_per_rad
    settings = OmegaConf.to_container(nav.repeat, resolve=True)
    odometry = OdometryError(**OmegaConf.to_container(nav.odometry, resolve=True))
    runs, frames, tracks, per_lap = [], [], {}, {}
    total_m = sum(c.laps * path.length for c in conditions) * len(sensors)
    with tqdm(total=total_m, unit="m", desc="navigate", leave=False) as bar:
        for cond in conditions:
            # The same odometry error and image noise for every combination of a condition: a paired comparison.
            odo = replace(odometry, seed=zlib.crc32(f"{cfg.seed}/{cond.name}/odometry".encode()))
            render_fn = make_render(world, camera, levels, nav.render == "direct", int(cfg.seed), cond.name)
            for name, sensor in sensors.items():
                bar.set_postfix_str(f"{cond.name} {name}")
                run_settings = RepeatSettings(**{**settings, "laps": cond.laps, "latency_s": latency[name]})
                traj = repeat(taught, sensor, odo, run_settings, cond.time, px_per_rad,
                              render_fn if sensor.needs_images else None, progress=bar.update)
                bar.update(max(0.0, cond.laps * path.length - traj.s_odo[-1]))  # a lost run's remaining metres
                metrics = run_metrics(traj, path, float(nav.corridor_m)).to_dict()
                run_name = f"{cond.name}/{name}"
                runs.append({"run": run_name, "combination": name, "condition": cond.name, "laps": cond.laps,
                             "start_time": cond.time, "metrics": metrics})
                frames.append(trajectory_frame(run_name, name, cond.name, traj, path))
                tracks.setdefault(cond.name, {})[name] = (traj.x, traj.y)
                if cond.laps > 1:
                    per_lap.setdefault(cond.name, {})[name] = metrics["lateral_rms_per_lap"]
    return runs, frames, tracks, per_lap


def run(cfg: DictConfig) -> None:
    started = time.perf_counter()
    nav = cfg.navigate
    if nav.render not in ("pyramid", "direct"):
        raise StageError(f"navigate.render must be pyramid or direct, got {nav.render!r}")
    layout = layout_of(cfg)
    world, camera = simulated_world(cfg)
    path = TaughtPath.from_route(world.route, float(nav.path.start_m),
                                 None if nav.path.length_m is None else float(nav.path.length_m))
    conditions = conditions_of(cfg, path.closed)
    names = resolve_combinations(cfg, layout)
    if not names:
        raise StageError("navigate.combinations: nothing to run")
    latency = latencies(cfg, layout, names)
    small = eval_camera(camera, int(cfg.rectify.pyramid_levels))
    builder = SensorBuilder(cfg, layout, small.px_per_rad)
    sensors = {name: builder.build(name) for name in names}  # every missing artifact fails here, before any run
    taught = teach_sensors(cfg, world, camera, path, sensors)
    runs, frames, tracks, per_lap = drive(cfg, world, camera, taught, conditions, sensors, latency)

    table = to_markdown(summary_table(_finite(runs)), index=False, floatfmt=".3g")
    summary = {
        "settings": {**OmegaConf.to_container(nav, resolve=True), "px_per_rad": small.px_per_rad,
                     "eval_size": [small.width, small.height], "path_length_m": path.length,
                     "closed": path.closed, "n_map_images": len(taught.maps)},
        "runs": runs,
        "latencies": {k: v for k, v in latency.items() if v is not None},
        "provenance": provenance(cfg),
        "seconds": time.perf_counter() - started,
    }
    title = f"{cfg.dataset.name}: teach {nav.teach_time}, {path.length:.0f} m {'loop' if path.closed else 'path'}"
    with atomic_dir(navigation_dir(layout)) as out:
        write_json_atomic(out / "summary.json", _finite(summary))
        write_csv_atomic(out / "trajectories.csv", pd.concat(frames, ignore_index=True))
        figures = {"trajectories.png": figure_png(plot_trajectories(path, tracks, float(nav.corridor_m), title)),
                   "convergence.png": figure_png(plot_convergence(per_lap, title))}
        for name, data in figures.items():
            write_bytes_atomic(out / name, data)
        write_text_atomic(out / "table.md", table)
        report = "\n".join(navigation_report(_finite(summary), table))
        write_text_atomic(out / "report.md", report)
        write_text_atomic(out / "report.html", markdown_to_html(
            report, {name: figures[name] for name in NAVIGATION_FIGURES}, f"navigation {cfg.dataset.name}"))
    print(table)
    print(f"navigate: {len(runs)} runs in {summary['seconds']:.0f} s -> {navigation_dir(layout)}")


main = stage_main(run)

if __name__ == "__main__":
    main()
