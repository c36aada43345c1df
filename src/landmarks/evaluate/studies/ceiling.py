"""The ceiling of landmarks: the aligners handed the synthetic world's own static instances instead of a detector's.

The landmark aligners have two limits in series: the mask methods' masks cover the world's static structure poorly,
and the detectors reproduce the masks poorly. This study removes both. For every evaluation image it takes the
static instances of the rendered label image (:func:`landmarks.detect.world_labels.static_instances`: each
building, lamp post, sign pole, tree and the skyline; between a minimum and a maximum share of the image) as
detections with score 1 (:func:`oracle_detections`), runs each aligner on every evaluation pair with them through
the align stage's own loop (:func:`align_with`, :func:`landmarks.align.pairs.align_pairs`; combinations
``world-<aligner>``, ``world`` not being a mask method), and compares their errors per pair condition with the ground
truth and, on the same pairs, with reference alignments (the strongest baseline's and SIFT's;
:func:`ceiling_figures`, from :mod:`landmarks.evaluate.studies.compare`). An aligner's undecided pairs (``ok``
False) count with the shift it returned, 0, as in the score stage.

Arrays, frames and dataclasses in and out; the stages read and write the files: ``stages/ceiling_align.py`` one
aligner's table (one DVC stage per aligner, so that a changed aligner re-runs its own row), ``stages/ceiling.py``
the figures from every row.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from tqdm import tqdm

from landmarks.align.pairs import align_pairs
from landmarks.artifacts.layout import Layout
from landmarks.data.records import DataError
from landmarks.data.synthetic.labels import is_static
from landmarks.detect.world_labels import static_instances
from landmarks.evaluate.errors import _json_float
from landmarks.evaluate.inference import Interval
from landmarks.evaluate.studies.compare import condition_masks, condition_scores, mean_differences, n_places
from landmarks.evaluate.tables import to_markdown
from landmarks.types.detections import Detections
from landmarks.types.runs import Runs

#: The "method" of the oracle's combinations (``world-<aligner>``): the world's own instances, no mask method.
ORACLE = "world"


def oracle_layout(layout: Layout, study: str) -> Layout:
    """The layout whose ``alignment_csv(ORACLE, a)`` is ``<dataset>/<studies>/<study>/world-<a>.csv`` and whose
    ``alignment_timing_csv`` is under ``<results>/timing/<study>/<dataset>/`` (``write_alignment``'s two files;
    seed-free, as the oracle is). The seconds stay outside the dataset's timing folder, which score and report read
    (as navigate's do)."""
    names, dataset = layout.names, layout.root.name
    return replace(layout, root=layout.results_root, baseline_method=ORACLE, names={
        **names, "alignment": f"{dataset}/{names['studies']}/{study}", "timing": f"{names['timing']}/{study}/{dataset}"})


# --------------------------------------------------------------------------------------------------------------
# The oracle's detections


def oracle_detections(rect, *, min_area_fraction: float, max_area_fraction: float
                      ) -> dict[int, dict[str, tuple[Detections, float]]]:
    """fold index -> image id -> (the static instances of the image's label image as Detections, 0 s), for every
    evaluation image of every fold (``landmarks.align.pairs.align_pairs``'s ``detections``).

    ``rect``: a ``landmarks.artifacts.rectified.Rectified`` (``folds``, ``fold_eval_image_ids``, ``labels``,
    ``eval_shape``, ``has_labels``, ``root``). The instances are at the evaluation size, at least
    ``min_area_fraction`` and at most ``max_area_fraction`` of the image (the infer stage's limit), score 1. A
    dataset without label images (only the synthetic world renders them) is one line (``DataError``)."""
    if not rect.has_labels():
        raise DataError(f"{rect.root}: no label images: the ceiling study hands the aligners the world's own static "
                        f"instances, which only the synthetic world renders (run it with dataset=synthetic)")
    cache: dict[str, tuple[Detections, float]] = {}
    out = {}
    for fold in rect.folds:
        ids = rect.fold_eval_image_ids(fold)
        for image_id in tqdm(ids, desc=f"world labels fold {fold.index}", unit="image", leave=False):
            if image_id not in cache:
                masks = static_instances(rect.labels(image_id), is_static, rect.eval_shape, min_area_fraction,
                                         max_area_fraction)
                cache[image_id] = (Detections.from_masks(masks), 0.0)
        out[fold.index] = {i: cache[i] for i in ids}
    return out


@dataclass(frozen=True)
class OracleSummary:
    """What the oracle handed the aligners: its images and instances per image, the area limits."""

    n_images: int
    instances_per_image: float
    min_area_fraction: float
    max_area_fraction: float

    def to_dict(self) -> dict:
        return {"n_images": self.n_images, "instances_per_image": _json_float(self.instances_per_image),
                "min_area_fraction": self.min_area_fraction, "max_area_fraction": self.max_area_fraction}


def oracle_summary(detections: Mapping[int, Mapping[str, tuple[Detections, float]]], *, min_area_fraction: float,
                   max_area_fraction: float) -> OracleSummary:
    """:class:`OracleSummary` of :func:`oracle_detections`' result (an image of several folds counted once)."""
    per_image = {i: len(d) for fold in detections.values() for i, (d, _) in fold.items()}
    counts = np.array(list(per_image.values()), dtype=float)
    return OracleSummary(len(per_image), float(counts.mean()) if counts.size else float("nan"),
                         float(min_area_fraction), float(max_area_fraction))


# --------------------------------------------------------------------------------------------------------------
# The aligners with them


def align_with(rect, aligners: Mapping[str, object], detections, method: str = ORACLE) -> dict[str, pd.DataFrame]:
    """Each aligner over every evaluation pair with ``detections`` (fold -> image id -> (Detections, seconds)),
    through the align stage's loop: combination name (``<method>-<aligner>``) -> the align stage's table."""
    return {f"{method}-{name}": align_pairs(rect, aligner, detections, desc=f"{method}-{name}")
            for name, aligner in aligners.items()}


def with_alignments(runs: Runs, frames: Mapping[str, pd.DataFrame], pair_ids: Sequence[int]) -> Runs:
    """``runs`` (the references, loaded from their alignment files) plus each frame of ``frames`` (combination ->
    the align stage's table) as a seed-free combination, its rows taken in ``pair_ids`` order (``runs``' pairs).
    A frame without exactly those pairs is a ``ValueError``."""
    ids = [int(i) for i in pair_ids]
    estimate, ok = dict(runs.estimate), dict(runs.ok)
    for name, frame in frames.items():
        if sorted(frame["pair_id"].astype(int).tolist()) != sorted(ids):
            raise ValueError(f"{name}: {len(frame)} rows for the {len(ids)} pairs compared")
        rows = frame.set_index("pair_id").loc[ids]
        estimate[name] = np.tile(rows["estimate_px"].to_numpy(float), (len(runs.seeds), 1))
        ok[name] = np.tile(rows["ok"].to_numpy(bool), (len(runs.seeds), 1))
    return Runs(runs.seeds, runs.gt, runs.places, estimate, ok, dict(runs.seconds), runs.conditions)


# --------------------------------------------------------------------------------------------------------------
# The figures


@dataclass(frozen=True)
class ConditionFigures:
    """One combination on one condition's pairs: its errors against the ground truth, and its mean error minus each
    reference's on the same pairs (``minus``: reference combination -> :class:`Interval`; none against itself)."""

    n_pairs: int
    n_places: int
    n_undecided: int
    n_failures: int
    mean_error_px: float
    median_error_px: float
    failure_rate: float
    minus: dict[str, Interval]

    def to_dict(self) -> dict:
        return {"n_pairs": self.n_pairs, "n_places": self.n_places, "n_undecided": self.n_undecided,
                "n_failures": self.n_failures, "mean_error_px": _json_float(self.mean_error_px),
                "median_error_px": _json_float(self.median_error_px), "failure_rate": _json_float(self.failure_rate),
                "minus": {ref: iv.to_dict() for ref, iv in self.minus.items()}}


@dataclass(frozen=True)
class CeilingFigures:
    """Every combination's :class:`ConditionFigures` per condition (``"all"`` first), the references compared with
    (the strongest first), the failure threshold (pixels at the evaluation width) and the bootstrap's settings."""

    threshold_px: float
    references: list[str]
    conditions: list[str]
    combinations: dict[str, dict[str, ConditionFigures]]
    bootstrap: dict

    def to_dict(self) -> dict:
        return {"threshold_px": self.threshold_px, "references": list(self.references),
                "conditions": list(self.conditions), "bootstrap": dict(self.bootstrap),
                "combinations": {name: {c: f.to_dict() for c, f in per.items()}
                                 for name, per in self.combinations.items()}}


def ceiling_figures(runs: Runs, combinations: Sequence[str], references: Sequence[str], *, threshold_px: float,
                    n_resamples: int, seed: int, level: float) -> CeilingFigures:
    """The figures of ``combinations`` and of the ``references`` themselves (in that order), per condition of the
    pairs and for all of them: mean and median error, failures (error over ``threshold_px``, in the errors' pixels)
    and undecided pairs, and the mean difference from each reference with its ``level`` bootstrap interval over
    places (``n_resamples`` resamples drawn with ``seed``)."""
    masks = condition_masks(runs)
    out = {}
    for name in dict.fromkeys([*combinations, *references]):
        scores = condition_scores(runs, name, masks, threshold_px)
        minus = {ref: mean_differences(runs, name, ref, masks, n_resamples=n_resamples, seed=seed, level=level)
                 for ref in references if ref != name}
        out[name] = {c: ConditionFigures(s.n_pairs, n_places(runs, masks[c]), s.n_undecided, s.n_failures,
                                         s.mean_error_px, s.median_error_px, s.failure_rate,
                                         {ref: minus[ref][c] for ref in minus})
                     for c, s in scores.items()}
    return CeilingFigures(float(threshold_px), list(references), list(masks), out,
                          {"n_resamples": int(n_resamples), "seed": int(seed), "level": float(level)})


def ceiling_document(figures: CeilingFigures, oracle: OracleSummary, *, width: float, rectified: str | None) -> dict:
    """``ceiling.json``: the figures, what the oracle handed the aligners, the evaluation width and the rectified
    artifact they were computed from (no seconds: the same bytes on every run)."""
    return {"study": "ceiling", "method": ORACLE, "width": float(width), "rectified": rectified,
            "oracle": oracle.to_dict(), **figures.to_dict()}


def _difference(iv: Interval | None) -> str:
    if iv is None or iv.estimate is None or not np.isfinite(iv.estimate):
        return "-"
    return f"{iv.estimate:+.2f} [{iv.low:+.2f}, {iv.high:+.2f}]"


def ceiling_markdown(figures: CeilingFigures, oracle: OracleSummary, *, width: float) -> str:
    """``ceiling.md``: a table per condition (all pairs first), a row per combination, then the references."""
    level = round(100 * figures.bootstrap["level"])
    lines = [
        "# The ceiling: the synthetic world's own landmarks",
        "",
        (f"Every evaluation image's static instances (each building, lamp post, sign pole, tree and the skyline, from "
        f"its label image; at least {100 * oracle.min_area_fraction:.3g} % and at most "
        f"{100 * oracle.max_area_fraction:.3g} % of the image: {oracle.instances_per_image:.1f} per image over "
        f"{oracle.n_images} images) handed to each aligner as detections (`{ORACLE}-<aligner>`). Errors in pixels "
        f"at {width:g} px wide; failures: error over {figures.threshold_px:g} px; undecided pairs count with the "
        f"shift they returned (0). `minus <reference>`: the row's mean error minus the reference's on the same "
        f"pairs (negative: better), {level} % bootstrap interval resampling places ({figures.bootstrap['n_resamples']} resamples). "
        f"References: {', '.join(f'`{r}`' for r in figures.references)} (the strongest baseline first)."),
    ]
    for cond in figures.conditions:
        rows = {name: per[cond] for name, per in figures.combinations.items()}
        first = next(iter(rows.values()))
        table = pd.DataFrame(
            [{"combination": name, "mean px": f.mean_error_px, "median px": f.median_error_px,
              "failures %": 100 * f.failure_rate, "undecided": f.n_undecided,
              **{f"minus {ref} [{level} % CI] px": _difference(f.minus.get(ref)) for ref in figures.references}}
             for name, f in rows.items()]).set_index("combination")
        lines += ["", f"## {cond}: {first.n_pairs} pairs, {first.n_places} places", "",
                  to_markdown(table, floatfmt=".2f").rstrip("\n")]
    return "\n".join(lines) + "\n"
