"""The navigation experiment's outputs: summary (settings, runs, latencies, provenance), the table of runs, the
figures, and the report in markdown and as a self-contained HTML page."""

from __future__ import annotations

import io
import math
import platform
from collections.abc import Mapping
from dataclasses import dataclass

import pandas as pd

from landmarks.evaluate.html import markdown_to_html
from landmarks.evaluate.tables import to_markdown
from landmarks.navigation.experiment import NavigationRun
from landmarks.navigation.figures import plot_convergence, plot_trajectories

FIGURES = ("trajectories.png", "convergence.png")


@dataclass
class NavigationReport:
    """summary: strict-JSON-safe dict; steps: one row per control step; table: the runs in markdown; files: every
    other output, file name -> bytes (the figures' PNG; table.md, report.md and report.html in UTF-8)."""

    summary: dict
    steps: pd.DataFrame
    table: str
    files: dict[str, bytes]


def provenance(precision_setting: str, commit: str, config_hash: str) -> dict:
    """What the trajectories depend on besides the settings: the detector precision actually used (on the CPU),
    the device, the code's commit and the configuration's hash."""
    from landmarks.detect.precision import resolve_precision  # torch: only when a report is made

    return {"precision": resolve_precision(precision_setting, "cpu"), "precision_setting": precision_setting,
            "device": f"cpu ({platform.processor() or platform.machine()})", "commit": commit,
            "config_hash": config_hash}


def finite(obj):
    """JSON-safe copy: NaN and infinities become None (summary.json is strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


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


def report_lines(summary: dict, table: str) -> list[str]:
    """Markdown lines of the report: the settings, the table of runs and the figures (relative links)."""
    s = summary["settings"]
    odo, rep = s["odometry"], s["repeat"]
    conditions = ", ".join(
        f"{c['name']} ({c['time']}, {c.get('laps', 1)} lap{'s' if c.get('laps', 1) > 1 else ''}"
        + (f", repeating a teach at {c['teach']}" if c.get("teach") is not None else "") + ")"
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
    for name in FIGURES:
        lines += [f"![navigation {name[:-4]}]({name})", ""]
    return lines


def figure_png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def navigation_report(result: NavigationRun, configured: Mapping, latency: Mapping[str, float | None],
                      provenance: dict, dataset: str) -> NavigationReport:
    """The outputs of one experiment. configured: the settings as configured (written as they are, with the
    evaluation camera and the path's facts added; the report reads its teach_time, conditions, odometry, repeat,
    speed, spacing, corridor and perfect depth); latency: per combination, None when measured; dataset: its name, for
    the titles. The run's wall time is not among them: the navigate stage writes it to a timing file of its own."""
    path, small = result.path, result.camera
    summary = finite({
        "settings": {**configured, "px_per_rad": small.px_per_rad, "eval_size": [small.width, small.height],
                     "path_length_m": path.length, "closed": path.closed, "n_map_images": result.n_map_images},
        "runs": result.runs,
        "latencies": {k: v for k, v in latency.items() if v is not None},
        "provenance": provenance,
    })
    table = to_markdown(summary_table(finite(result.runs)), index=False, floatfmt=".3g")
    title = f"{dataset}: teach {configured['teach_time']}, {path.length:.0f} m {'loop' if path.closed else 'path'}"
    corridor = float(configured["corridor_m"])
    figures = {"trajectories.png": figure_png(plot_trajectories(path, result.tracks, corridor, title)),
               "convergence.png": figure_png(plot_convergence(result.per_lap, title))}
    markdown = "\n".join(report_lines(summary, table))
    html = markdown_to_html(markdown, {name: figures[name] for name in FIGURES}, f"navigation {dataset}")
    texts = {"table.md": table, "report.md": markdown, "report.html": html}
    return NavigationReport(summary, result.steps, table, {**figures, **{k: v.encode() for k, v in texts.items()}})
