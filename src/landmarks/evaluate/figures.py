"""The report's figures: CDFs of absolute errors (the study's Figure 18) and their distributions (Figure 19), and
the error against the query's hour (per condition).

Every function returns a :class:`matplotlib.figure.Figure` on an Agg canvas, built without ``pyplot``, so no
global figure registry holds on to it and nothing needs a display; save it with ``fig.savefig(path)``.
Pixel lengths taken as parameters are at ``reference_width`` and scaled to ``width``, as in
:mod:`landmarks.evaluate.errors`; the errors are in pixels at ``width``.
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Mapping

import numpy as np
import scipy.stats
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from landmarks.evaluate.errors import (
    BASELINE,
    errors_by_combination,
    scale_px,
    split_combination,
)
from landmarks.evaluate.stats import select_representatives

#: The ``gid`` of the vertical line marking the failure threshold (lets callers and tests tell it from data).
THRESHOLD_GID = "failure-threshold"
_BASELINE_STYLE = dict(color="black", linestyle="--", linewidth=1.4)
_REFERENCE_STYLE = dict(color="0.5", linestyle=":", linewidth=1.6)
#: The ``gid`` of a bootstrap band (a filled area around a CDF).
BAND_GID = "bootstrap-band"


def _new_figure(figsize: tuple[float, float]) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _palette(names: Iterable[str]) -> dict[str, tuple]:
    """A fixed colour per name, so an aligner keeps its colour across panels."""
    names = list(dict.fromkeys(names))
    cmap = colormaps["tab10" if len(names) <= 10 else "tab20"]
    return {n: cmap(i % cmap.N) for i, n in enumerate(names)}


def _draw_ecdf(ax: Axes, errors: np.ndarray, t_max: float, **style) -> Line2D | None:
    """The exact empirical CDF as a step line from t = 0 to ``t_max`` (beyond the largest error if need be)."""
    if errors.size == 0:
        return None
    cdf = scipy.stats.ecdf(errors).cdf
    x, p = cdf.quantiles, cdf.probabilities
    xs = np.r_[0.0, x, max(t_max, x[-1])]
    ys = np.r_[0.0, p, p[-1]]
    (line,) = ax.plot(xs, ys, drawstyle="steps-post", **style)
    return line


def _finish_cdf_axes(ax: Axes, threshold: float, t_max: float, width: float | None, title: str | None) -> None:
    label = f"failure threshold ({threshold:g} px)"
    ax.axvline(threshold, color="0.45", linestyle=":", linewidth=1.2, gid=THRESHOLD_GID, label=label)
    ax.set_xlim(0, t_max)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("absolute error t [px]" if width is None else f"absolute error t [px at {width:g} px width]")
    ax.set_ylabel("F(t) = P(error ≤ t)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    if title:
        ax.set_title(title)


def plot_cdf(
    errors,
    *,
    ax: Axes | None = None,
    dashed: Iterable[str] = (BASELINE,),
    threshold_px: float,
    max_t_px: float,
    width: float | None = None,
    reference_width: float | None = None,
    title: str | None = None,
    colors: Mapping[str, object] | None = None,
    linewidths: Mapping[str, float] | None = None,
    dotted: Iterable[str] = (),
    bands: Mapping[str, tuple] | None = None,
) -> Figure:
    """Empirical CDFs of absolute errors, one line per series, with the failure threshold marked.

    Parameters
    ----------
    errors : mapping of str to array_like, or DataFrame
        Absolute errors per series (label); see :func:`~landmarks.evaluate.errors.errors_by_combination`.
        Series without errors are skipped.
    ax : Axes, optional
        Draw into this axes; default a new figure.
    dashed : iterable of str
        Series drawn black and dashed (the SIFT baseline).
    threshold_px : float
        Failure threshold at ``reference_width``, drawn as a dotted vertical line with ``gid`` THRESHOLD_GID.
    max_t_px : float
        Right end of the t axis at ``reference_width`` (``score.cdf_max_px``).
    width, reference_width : float
        Evaluation and reference widths in pixels.
    title : str, optional
    colors, linewidths : mapping of str, optional
        Per-series colour and line width (defaults: a tab10 colour, 1.6).
    dotted : iterable of str
        Series drawn grey and dotted (the no-information reference).
    bands : mapping of str to (t, low, high), optional
        Per series, a band (e.g. the pointwise bootstrap interval of F) drawn as a filled area with ``gid``
        BAND_GID, in the series' colour.

    Returns
    -------
    Figure
        The figure of ``ax`` (or the new one). Its axes hold one line per non-empty series plus the threshold.
    """
    errs = errors_by_combination(errors)
    dashed, dotted, bands = set(dashed), set(dotted), bands or {}
    threshold = scale_px(threshold_px, width, reference_width)
    t_max = scale_px(max_t_px, width, reference_width)
    if ax is None:
        ax = _new_figure((6.0, 4.0)).add_subplot()
    colors = {**_palette(n for n in errs if n not in dashed | dotted), **(colors or {})}
    linewidths = linewidths or {}
    for name, e in errs.items():
        if name in dashed:
            style = dict(_BASELINE_STYLE)
        elif name in dotted:
            style = dict(_REFERENCE_STYLE)
        else:
            style = dict(color=colors[name], linewidth=1.6)
        if name in linewidths:
            style["linewidth"] = linewidths[name]
        _draw_ecdf(ax, e, t_max, label=name, **style)
        if name in bands:
            bt, lo, hi = (np.asarray(x, dtype=float) for x in bands[name])
            ax.fill_between(bt, lo, hi, step="post", color=style["color"], alpha=0.18, linewidth=0, gid=BAND_GID)
    _finish_cdf_axes(ax, threshold, t_max, width, title)
    return ax.figure


def plot_cdf_grid(
    errors,
    representatives: Iterable[str] | None = None,
    *,
    baseline: str = BASELINE,
    threshold_px: float,
    max_t_px: float,
    width: float | None = None,
    reference_width: float | None = None,
    ncols: int = 3,
    panel_size: tuple[float, float] = (4.6, 3.4),
    title: str | None = None,
    references: Iterable[str] = (),
    bands: Mapping[str, tuple] | None = None,
) -> Figure:
    """The study's Figure 18: one CDF panel per mask method, then one comparing the representatives.

    A mask method's panel shows all its aligners (legend: the aligner; its representative drawn thicker and
    marked "(rep.)") and the ``baseline`` dashed. A method whose only combination is the baseline gets no
    panel of its own. The last panel shows the representatives (legend: the combination), baseline dashed.

    Parameters
    ----------
    errors : mapping of str to array_like, or DataFrame
        Absolute errors per combination ``"<method>-<aligner>"``.
    representatives : iterable of str, optional
        Default: :func:`~landmarks.evaluate.stats.select_representatives` at the same threshold.
    baseline : str
        Drawn dashed in every panel when present.
    threshold_px, max_t_px, width, reference_width : float
        As in :func:`plot_cdf`.
    ncols : int
        Panels per row; unused grid cells are removed.
    panel_size : (float, float)
        Inches per panel.
    title : str, optional
        Figure title (e.g. the dataset).
    references : iterable of str
        Series drawn grey and dotted in every panel (the no-information reference); they get no panel and are not
        representatives.
    bands : mapping of str to (t, low, high), optional
        Bands drawn around the representatives' (and references') CDFs in the last panel (bootstrap intervals).

    Returns
    -------
    Figure
        With ``n_methods + 1`` axes, in order of the methods' first appearance.
    """
    errs = errors_by_combination(errors)
    refs = {n: errs.pop(n) for n in list(references) if n in errs}
    scaling = dict(threshold_px=threshold_px, width=width, reference_width=reference_width)
    kw = dict(scaling, max_t_px=max_t_px)
    if representatives is None:
        reps = select_representatives(errs, baseline=baseline, **scaling)
    else:
        reps = list(representatives)
    by_method: dict[str, list[str]] = {}
    for name in errs:
        by_method.setdefault(split_combination(name)[0], []).append(name)
    panels = {m: names for m, names in by_method.items() if [n for n in names if n != baseline]}

    n_axes = len(panels) + 1
    ncols = max(1, min(ncols, n_axes))
    nrows = -(-n_axes // ncols)
    fig = _new_figure((panel_size[0] * ncols, panel_size[1] * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax in axes[n_axes:]:
        fig.delaxes(ax)

    aligner_colors = _palette(split_combination(n)[1] for n in errs if n != baseline)
    base = {baseline: errs[baseline]} if baseline in errs else {}
    for ax, (method, names) in zip(axes, panels.items()):
        series, colors, widths = {}, {}, {}
        for n in names:
            if n == baseline:
                continue
            label = split_combination(n)[1] + (" (rep.)" if n in reps else "")
            series[label], colors[label] = errs[n], aligner_colors[split_combination(n)[1]]
            widths[label] = 2.6 if n in reps else 1.4
        panel = f"mask: {method}"
        plot_cdf({**series, **base, **refs}, ax=ax, dashed=base, dotted=refs, title=panel, colors=colors,
                 linewidths=widths, **kw)
    ax = axes[len(panels)]
    plot_cdf({**{n: errs[n] for n in reps if n in errs}, **refs}, ax=ax, dashed=[baseline], dotted=refs,
             bands=bands, title="representatives", **kw)
    if title:
        fig.suptitle(title)
    return fig


def plot_error_distribution(
    errors,
    *,
    order: Iterable[str] | None = None,
    kind: str = "box",
    threshold_px: float | None,
    width: float | None = None,
    reference_width: float | None = None,
    log: bool = False,
    title: str | None = "Absolute error per representative",
) -> Figure:
    """The study's Figure 19: box (or violin) plots of the absolute errors, one per combination.

    Parameters
    ----------
    errors : mapping of str to array_like, or DataFrame
        Absolute errors per combination (typically the representatives); series without errors are skipped.
    order : iterable of str, optional
        Which series, left to right; default the input order.
    kind : {"box", "violin"}
        Box plots show median, quartiles, 1.5 IQR whiskers, outliers, and the mean as a triangle; violins show
        the density with median and extremes.
    threshold_px : float or None
        Failure threshold at ``reference_width``, drawn as a dotted horizontal line; None for none.
    width, reference_width : float
        Evaluation and reference widths in pixels.
    log : bool
        Symmetric-log error axis (linear below 1 px), for heavy tails; errors may be 0.
    title : str or None

    Returns
    -------
    Figure
        With one axes.
    """
    errs = errors_by_combination(errors)
    names = [n for n in (errs if order is None else order) if errs[n].size]
    data = [errs[n] for n in names]
    fig = _new_figure((max(4.0, 0.9 * len(names) + 2.0), 4.2))
    ax = fig.add_subplot()
    positions = np.arange(1, len(names) + 1)
    if kind == "box":
        if data:  # matplotlib refuses an empty list of series with no labels
            ax.boxplot(data, positions=positions, tick_labels=names, showmeans=True)
    elif kind == "violin":
        if data:
            ax.violinplot(data, positions=positions, showmedians=True)
        ax.set_xticks(positions, names)
    else:
        raise ValueError(f"kind must be 'box' or 'violin', got {kind!r}")
    if threshold_px is not None:
        t = scale_px(threshold_px, width, reference_width)
        label = f"failure threshold ({t:g} px)"
        ax.axhline(t, color="0.45", linestyle=":", linewidth=1.2, gid=THRESHOLD_GID, label=label)
        ax.legend(loc="upper left", fontsize="small")
    if log:
        ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(bottom=0)  # errors are non-negative; also crops violins' density tails below 0
    ax.set_ylabel("absolute error [px]" if width is None else f"absolute error [px at {width:g} px width]")
    ax.set_xlabel("combination (mask method-aligner)")
    ax.tick_params(axis="x", labelrotation=30)
    for lbl in ax.get_xticklabels():
        lbl.set_horizontalalignment("right")
    ax.grid(axis="y", alpha=0.3)
    if title:
        ax.set_title(title)
    return fig


def plot_error_by_hour(
    errors,
    hours,
    *,
    conditions=None,
    threshold_px: float | None,
    width: float | None = None,
    reference_width: float | None = None,
    title: str | None = "Error against the query's hour",
) -> Figure:
    """Mean and median absolute error against the query's local hour, one panel per combination.

    ``errors``: combination -> (S, N) or (N,) absolute errors; ``hours``: (N,) the query's hour of day (0-24);
    ``conditions`` (N,) optional labels: each hour's marker is coloured by its most common label.
    """
    errs = {k: np.atleast_2d(np.asarray(v, dtype=float)) for k, v in errors.items()}
    hours = np.asarray(hours, dtype=float)
    slots = np.unique(np.round(hours, 1))
    n = max(1, len(errs))
    cols = min(3, n)
    rows = -(-n // cols)
    fig = _new_figure((4.2 * cols, 3.2 * rows))
    colours = _palette(sorted(set(np.asarray(conditions).astype(str)))) if conditions is not None else {}
    for k, (name, e) in enumerate(errs.items()):
        ax = fig.add_subplot(rows, cols, k + 1)
        mean = [e[:, np.round(hours, 1) == h].mean() for h in slots]
        median = [np.median(e[:, np.round(hours, 1) == h]) for h in slots]
        ax.plot(slots, mean, "-", color="0.3", label="mean")
        ax.plot(slots, median, "--", color="0.6", label="median")
        if conditions is not None:
            cond = np.asarray(conditions).astype(str)
            for h, m in zip(slots, mean):
                labels, counts = np.unique(cond[np.round(hours, 1) == h], return_counts=True)
                ax.plot([h], [m], "o", color=colours[labels[np.argmax(counts)]])
            for label, colour in colours.items():
                ax.plot([], [], "o", color=colour, label=label)
        if threshold_px is not None:
            ax.axhline(scale_px(threshold_px, width, reference_width), color="0.45", linestyle=":",
                       linewidth=1.0, gid=THRESHOLD_GID)
        ax.set_title(name, fontsize="medium")
        ax.set_xlim(0, 24)
        ax.set_xticks(range(0, 25, 4))
        ax.set_ylim(bottom=0)
        ax.set_xlabel("query hour (local)")
        ax.set_ylabel("abs. error [px]" if width is None else f"abs. error [px at {width:g}]")
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize="x-small")
    if title:
        fig.suptitle(title)
    return fig


def figure_png(fig: Figure, dpi: int = 110) -> bytes:
    """``fig`` as PNG bytes (the reports embed their figures in their HTML and write them under ``figures/``)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
