"""Every combination against the baselines, per pair condition: what the report shows for its representatives, for
every combination aligned (extra aligners included), over one training seed or several.

For each reference (the strongest baseline, chosen once on the tune places, and SIFT), over all pairs and on the
pairs of each condition label (``night-day``, ``summer-winter``, ...): each combination's mean / median error,
failure rate and undecided pairs (the score stage's :class:`~landmarks.evaluate.errors.Scores`, every seed's pairs
pooled), the standard deviation over seeds of its per-seed mean, its mean error over the reference's, its mean
difference from the reference on the same pairs with a bootstrap interval resampling places, the Wilcoxon
signed-rank test on per-place mean errors (Holm over the combinations of one table) and the number of seeds whose
mean is below the reference's (:mod:`landmarks.evaluate.studies.compare`). The references have no training seed:
their one run counts for every seed.

- :func:`versus_baselines`: the comparisons of a :class:`~landmarks.types.runs.Runs` (:class:`VersusBaseline`),
  JSON-ready (``to_dict``).
- :func:`versus_markdown`: one table per condition, every reference's columns side by side.
- :func:`versus_figure`: the error CDFs, a panel per condition (every seed's pairs pooled).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from landmarks.evaluate.errors import Scores, _json_float, scale_px
from landmarks.evaluate.figures import plot_cdf
from landmarks.evaluate.inference import Interval, PairedTest
from landmarks.evaluate.studies.compare import (
    condition_masks,
    condition_scores,
    mean_differences,
    n_places,
    paired_tests,
)
from landmarks.evaluate.tables import to_markdown
from landmarks.types.runs import Runs

SAME_PX = 1e-6  # two estimates this close are one answer (the same votes), not two that agree
SCORE_FIELDS = ("n_undecided", "n_failures", "mean_error_px", "median_error_px", "failure_rate")


@dataclass(frozen=True)
class VersusSettings:
    """``conf/studies/versus_baseline.yaml``: the failure threshold and the CDFs' right end (pixels at
    ``reference_width``), the tests' level and alternative, the bootstrap over places, how many combinations besides
    the references each CDF panel draws. No defaults: the values are conf's."""

    failure_px: float
    reference_width: float
    cdf_max_px: float
    alpha: float
    alternative: str
    bootstrap_resamples: int
    bootstrap_level: float
    bootstrap_seed: int
    figure_best: int

    @classmethod
    def from_dict(cls, conf: Mapping) -> VersusSettings:
        boot = conf["bootstrap"]
        return cls(failure_px=float(conf["failure_px"]), reference_width=float(conf["reference_width"]),
                   cdf_max_px=float(conf["cdf_max_px"]), alpha=float(conf["alpha"]),
                   alternative=str(conf["alternative"]), bootstrap_resamples=int(boot["resamples"]),
                   bootstrap_level=float(boot["level"]), bootstrap_seed=int(boot["seed"]),
                   figure_best=int(conf["figure_best"]))

    def threshold_at(self, width: float) -> float:
        return scale_px(self.failure_px, width, self.reference_width)


@dataclass(frozen=True)
class Versus:
    """One combination against one reference on one condition's pairs (``test`` None for the reference itself).

    ``same_estimate``: the share of the pairs (every seed's) on which the combination's estimate is the reference's
    to :data:`SAME_PX`: where a landmark aligner over the reference's features found no landmarks to use, it gives
    the reference's answer, and a tie with the reference then says nothing about the landmarks."""

    combination: str
    reference: str
    ratio: float
    difference: Interval | None
    test: PairedTest | None
    better_in: int
    same_estimate: float

    def to_dict(self) -> dict:
        return {"ratio": _json_float(self.ratio), "same_estimate": _json_float(self.same_estimate),
                "difference_px": None if self.difference is None else self.difference.to_dict(),
                "wilcoxon": None if self.test is None else {k: v for k, v in self.test.to_dict().items()
                                                            if k not in ("combination", "reference")},
                "better_in": self.better_in}


@dataclass(frozen=True)
class Condition:
    """Every combination on one condition's pairs (``"all"``: every pair): its scores (every seed's pairs pooled),
    the sd over seeds of its per-seed mean, and per reference its comparison; combinations by mean error."""

    condition: str
    n_pairs: int
    n_places: int
    scores: dict[str, Scores]
    sd_over_seeds: dict[str, float]
    versus: dict[str, dict[str, Versus]]  # reference -> combination -> comparison (every other combination)

    def order(self) -> list[str]:
        return sorted(self.scores, key=lambda n: (self.scores[n].mean_error_px, n))

    def to_dict(self) -> dict:
        rows = []
        for n in self.order():
            s = self.scores[n]
            rows.append({"combination": n, **{k: _json_float(v) if isinstance(v, float) else v
                                              for k, v in s.to_dict().items() if k in SCORE_FIELDS},
                         "sd_over_seeds": _json_float(self.sd_over_seeds[n]),
                         "versus": {ref: v[n].to_dict() for ref, v in self.versus.items() if n in v}})
        return {"condition": self.condition, "n_pairs": self.n_pairs, "n_places": self.n_places, "rows": rows}


@dataclass(frozen=True)
class VersusBaseline:
    """The comparisons of one dataset, one :class:`Condition` per condition label (every pair first).

    ``missing``: the combinations asked for that had no alignment (left out)."""

    dataset: str
    seeds: tuple[int, ...]
    width: float
    threshold_px: float
    references: tuple[str, ...]
    conditions: tuple[Condition, ...]
    settings: VersusSettings
    missing: tuple[str, ...] = ()

    def condition(self, label: str) -> Condition:
        return next(c for c in self.conditions if c.condition == label)

    def to_dict(self) -> dict:
        s = self.settings
        return {
            "dataset": self.dataset, "seeds": list(self.seeds), "eval_width": self.width,
            "threshold_px": self.threshold_px, "failure_px": s.failure_px, "reference_width": s.reference_width,
            "alpha": s.alpha, "alternative": s.alternative, "correction": "holm",
            "bootstrap": {"resamples": s.bootstrap_resamples, "level": s.bootstrap_level, "seed": s.bootstrap_seed},
            "references": list(self.references), "missing": list(self.missing),
            "conditions": [c.to_dict() for c in self.conditions],
        }


def versus_baselines(runs: Runs, references: Sequence[str], settings: VersusSettings, *, width: float,
                     dataset: str, missing: Sequence[str] = ()) -> VersusBaseline:
    """Every combination of ``runs`` against each of ``references`` (combinations of ``runs``, the strongest
    first; each is compared with every other combination, the other references included), over all pairs and per
    condition label (``runs.conditions``; all pairs only without them). ``width``: the evaluation width, errors are
    in its pixels and the threshold is scaled to it."""
    threshold = settings.threshold_at(width)
    masks = condition_masks(runs)
    names = list(runs.estimate)
    scores = {n: condition_scores(runs, n, masks, threshold) for n in names}
    boot = dict(n_resamples=settings.bootstrap_resamples, seed=settings.bootstrap_seed, level=settings.bootstrap_level)
    versus: dict[str, dict[str, dict[str, Versus]]] = {label: {} for label in masks}
    for ref in references:
        tests = paired_tests(runs, names, ref, masks, alpha=settings.alpha, alternative=settings.alternative)
        for n in names:
            if n == ref:
                continue
            diffs = mean_differences(runs, n, ref, masks, **boot)
            for label, mask in masks.items():
                mine, theirs = runs.errors(n)[:, mask].mean(axis=1), runs.errors(ref)[:, mask].mean(axis=1)
                ref_mean = scores[ref][label].mean_error_px
                same = np.abs(runs.estimate[n][:, mask] - runs.estimate[ref][:, mask]) <= SAME_PX
                versus[label].setdefault(ref, {})[n] = Versus(
                    n, ref, scores[n][label].mean_error_px / ref_mean if ref_mean > 0 else float("nan"),
                    diffs[label], tests[label][n], int(np.sum(mine < theirs)),
                    float(same.mean()) if same.size else float("nan"))
    conditions = []
    for label, mask in masks.items():
        seed_means = {n: runs.errors(n)[:, mask].mean(axis=1) for n in names}
        conditions.append(Condition(
            label, int(mask.sum()), n_places(runs, mask), {n: scores[n][label] for n in names},
            {n: float(m.std(ddof=1)) if m.size > 1 else float("nan") for n, m in seed_means.items()},
            {ref: versus[label].get(ref, {}) for ref in references}))
    return VersusBaseline(dataset, tuple(int(s) for s in runs.seeds), float(width), float(threshold),
                          tuple(references), tuple(conditions), settings, tuple(missing))


def _f(x: float | None, fmt: str = ".2f") -> str:
    return "-" if x is None or not np.isfinite(x) else format(x, fmt)


def condition_frame(result: VersusBaseline, label: str) -> pd.DataFrame:
    """The table of one condition: a row per combination (the references' too), by mean error; its scores, then
    per reference its ratio, difference [interval], Holm p-value and the seeds better than it. Cells are formatted
    text ("-": not applicable)."""
    c = result.condition(label)
    level = f"{100 * result.settings.bootstrap_level:g} %"
    rows = []
    for n in c.order():
        s = c.scores[n]
        cells = {"combination": n, "mean px": _f(s.mean_error_px), "sd over seeds": _f(c.sd_over_seeds[n]),
                 "median px": _f(s.median_error_px), "failures %": _f(100 * s.failure_rate, ".1f"),
                 "undecided": str(s.n_undecided)}
        for ref in result.references:
            v = c.versus[ref].get(n)
            d = None if v is None else v.difference
            cells.update({
                f"x {ref}": "-" if v is None else _f(v.ratio),
                f"minus {ref} [{level} CI] px":
                    "-" if d is None else f"{d.estimate:+.2f} [{d.low:+.2f}, {d.high:+.2f}]",
                f"p (Holm) vs {ref}": "-" if v is None else _f(v.test.p_adjusted, ".2g"),
                f"better than {ref} in": "-" if v is None else f"{v.better_in}/{len(result.seeds)}",
            })
        rows.append(cells)
    return pd.DataFrame(rows).set_index("combination")


def versus_markdown(result: VersusBaseline) -> str:
    """``versus_baseline.md``: what was compared, then one table per condition (every pair first)."""
    s = result.settings
    lines = [
        f"# Every combination against the baselines: {result.dataset}", "",
        f"- references: {', '.join(f'`{r}`' for r in result.references)} (the strongest baseline first); every other "
        "combination is compared with each, on the same pairs",
        f"- training seeds: {', '.join(map(str, result.seeds))}; mean, median, failures and undecided pairs pool the "
        "seeds, `sd over seeds` is the standard deviation of the per-seed means, `better than ... in` counts the "
        "seeds whose mean is below the reference's (the baselines have no training seed: their one run counts for "
        "every seed)",
        f"- failure: error over {s.failure_px:g} px at {s.reference_width:g} px wide ({result.threshold_px:g} px at "
        f"the evaluation width); errors in px at {result.width:g} px wide",
        f"- `minus`: mean difference from the reference on the same pairs (negative: better), "
        f"{100 * s.bootstrap_level:g} % percentile bootstrap interval over places ({s.bootstrap_resamples} resamples,"
        f" seed {s.bootstrap_seed}); `p (Holm)`: Wilcoxon signed-rank test on per-place mean errors ({s.alternative}),"
        " Holm over the combinations of one table; a pair's place is its map image's place",
    ]
    if result.missing:
        lines.append(f"- not aligned (left out): {', '.join(result.missing)}")
    lines.append("")
    for c in result.conditions:
        head = "; ".join(f"{ref} {_f(c.scores[ref].mean_error_px)} px mean, "
                         f"{_f(100 * c.scores[ref].failure_rate, '.1f')} % failures" for ref in result.references)
        lines += [f"## {c.condition}: {c.n_pairs} pairs, {c.n_places} places", "", head, "",
                  to_markdown(condition_frame(result, c.condition))]
    return "\n".join(lines)


def versus_figure(result: VersusBaseline, runs: Runs) -> Figure:
    """The error CDFs, a panel per condition (every pair first): the references (the strongest dashed) and the
    ``settings.figure_best`` other combinations of lowest mean error on that panel's pairs, every seed's pairs
    pooled; a combination keeps its colour across panels."""
    s, strongest = result.settings, result.references[0]
    masks = condition_masks(runs)
    shown = {c.condition: [*result.references,
                           *[n for n in c.order() if n not in result.references][:s.figure_best]]
             for c in result.conditions}
    names = list(dict.fromkeys(n for label in shown for n in shown[label] if n != strongest))
    cmap = colormaps["tab10" if len(names) <= 10 else "tab20"]
    colors = {n: cmap(i % cmap.N) for i, n in enumerate(names)}
    fig = Figure(figsize=(5.0 * len(masks), 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    for k, (label, mask) in enumerate(masks.items()):
        plot_cdf({n: runs.errors(n)[:, mask].ravel() for n in shown[label]}, ax=fig.add_subplot(1, len(masks), k + 1),
                 dashed=[strongest], colors=colors, threshold_px=s.failure_px, max_t_px=s.cdf_max_px,
                 width=result.width, reference_width=s.reference_width,
                 title=f"{label}: {int(mask.sum())} pairs, seeds {', '.join(map(str, result.seeds))}")
    return fig
