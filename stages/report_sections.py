"""Optional report sections from earlier stages' artifacts (mask quality, galleries), when they exist."""

from __future__ import annotations

import json

from stages.navigate import navigation_dir

NAVIGATION_FIGURES = ("trajectories.png", "convergence.png")


def navigation_section(layout) -> list[str]:
    """Markdown lines of the teach-and-repeat simulation (``stages.navigate``); none when it has not run.

    Reads ``<results>/<dataset>/navigation/summary.json`` and ``table.md``; the figures are referenced by their
    paths relative to ``<results>/<dataset>/`` (``extra_sections`` embeds them in the HTML).
    """
    nav = navigation_dir(layout)
    summary_file = nav / "summary.json"
    if not summary_file.is_file():
        return []
    summary = json.loads(summary_file.read_text())
    s = summary["settings"]
    odo, rep = s["odometry"], s["repeat"]
    conditions = ", ".join(f"{c['name']} ({c['time']}, {c.get('laps', 1)} lap{'s' if c.get('laps', 1) > 1 else ''})"
                           for c in s["conditions"])
    latency = "measured per frame" if rep["latency_s"] is None else f"fixed {rep['latency_s']:g} s"
    lines = [
        "## Navigation in simulation: does the robot get home?",
        "",
        f"Taught at {s['teach_time']} along the {s['path_length_m']:.0f} m {'loop' if s['closed'] else 'path'} at "
        f"{s['speed_mps']:g} m/s, a map image every {s['map_spacing_m']:g} m; repeated at: {conditions}.",
        f"- odometry error: gyro bias {odo['gyro_bias_rad_s']:g} rad/s, wheel slip {odo['slip_std']:g} "
        f"(correlation {odo['slip_tau_s']:g} s), start {odo['lateral_offset_m']:g} m left and "
        f"{odo['heading_offset_deg']:g} deg off",
        f"- correction: omega -= {rep['gain']:g} x shift / px_per_rad, at most {rep['camera_hz']:g} measurements "
        f"per second, latency {latency}; corridor ±{s['corridor_m']:g} m, a run beyond {rep['abort_m']:g} m is lost",
        f"- perfect: the exact shift of a landmark {s['perfect_depth_m']:g} m ahead; none: odometry only",
        "",
    ]
    table = nav / "table.md"
    if table.is_file():
        lines += [table.read_text().rstrip("\n"), ""]
    for name in NAVIGATION_FIGURES:
        if (nav / name).is_file():
            lines += [f"![navigation {name[:-4]}]({nav.name}/{name})", ""]
    return lines


def extra_sections(cfg, layout, figures: dict) -> list[str]:
    lines = navigation_section(layout)
    if lines:
        nav = navigation_dir(layout)
        for name in NAVIGATION_FIGURES:
            if (nav / name).is_file():
                figures[f"{nav.name}/{name}"] = (nav / name).read_bytes()
    return lines
