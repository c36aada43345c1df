"""Figures of repeat runs: a top view of the taught path, its corridor and the repeats (one panel per
condition, as the study's Figure 20), and the lateral RMS error per lap (convergence).

Functions return :class:`matplotlib.figure.Figure` objects on an Agg canvas, built without ``pyplot`` (as
``landmarks.evaluate.figures``), so nothing needs a display or holds on to them.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from landmarks.navigation.path import TaughtPath


def _subplots(n: int, size: tuple[float, float]):
    fig = Figure(figsize=(size[0] * n, size[1]), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(1, n, squeeze=False)[0]


def _colours(labels) -> dict[str, tuple]:
    """One colour per label, the same in every panel and figure (labels sorted, so runs agree)."""
    cmap = colormaps["tab10"]
    return {label: cmap(i % 10) for i, label in enumerate(sorted(labels))}


def plot_trajectories(path: TaughtPath, runs: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
                      corridor_m: float, title: str = "") -> Figure:
    """Top view, one panel per condition: ``runs[condition][label] = (x, y)`` of each repeat, over the taught
    path (black) and its corridor of ``corridor_m`` either side (grey). A repeat that was lost ends early."""
    fig, axes = _subplots(max(1, len(runs)), (4.8, 4.8))
    colours = _colours({label for r in runs.values() for label in r})
    normal = path.left_normal(path.s)
    left, right = path.xy + corridor_m * normal, path.xy - corridor_m * normal
    band = np.vstack([left, right[::-1]])
    for ax, (condition, by_label) in zip(axes, runs.items()):
        ax.fill(band[:, 0], band[:, 1], color="0.88", lw=0, label=f"corridor ±{corridor_m:g} m")
        ax.plot(path.xy[:, 0], path.xy[:, 1], color="k", lw=1.2, label="taught")
        ax.plot(*path.xy[0], "ko", ms=4)
        for label, (x, y) in by_label.items():
            ax.plot(x, y, color=colours[label], lw=0.9, label=label)
            ax.plot(x[-1], y[-1], "x", color=colours[label], ms=6)
        ax.set_title(condition)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes[0].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title)
    return fig


def plot_convergence(per_lap: Mapping[str, Mapping[str, list[float]]], title: str = "") -> Figure:
    """Lateral RMS error per lap, one panel per condition: ``per_lap[condition][label] = [rms lap 1, ...]``.
    BearNav's claim: heading-only correction on a closed path keeps this bounded (an initial offset decays)
    where odometry alone lets it grow lap after lap."""
    fig, axes = _subplots(max(1, len(per_lap)), (4.5, 3.6))
    colours = _colours({label for r in per_lap.values() for label in r})
    for ax, (condition, by_label) in zip(axes, per_lap.items()):
        for label, values in by_label.items():
            laps = np.arange(1, len(values) + 1)
            ax.plot(laps, values, "o-", color=colours[label], label=label)
        ax.set_yscale("log")
        ax.set_xlabel("lap")
        ax.set_ylabel("lateral RMS error (m)")
        ax.set_title(condition)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(True, which="both", alpha=0.3)
    if per_lap:
        axes[0].legend(fontsize=7, loc="best")
    else:
        axes[0].text(0.5, 0.5, "no condition with more than one lap", ha="center", transform=axes[0].transAxes)
    if title:
        fig.suptitle(title)
    return fig
