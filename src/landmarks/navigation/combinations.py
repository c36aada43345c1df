"""Which combinations the navigation experiment drives, which of them need a detector, and each one's latency.

A combination is ``perfect`` or ``none`` (the references, ``experiment.REFERENCES``), ``<method>-<aligner>``, or
one of two names expanded from the study's results: ``representatives`` (the report's stats.json: one per mask
method, plus the baseline) and ``best-fused`` (``<m>-fused`` for the mask method whose representative scores the
highest auc_at_threshold in scores.json).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from landmarks.data.records import DataError
from landmarks.navigation.experiment import REFERENCES


def best_fused(representatives: Sequence[str], scores: Mapping[str, dict], baseline_method: str) -> str | None:
    """``<m>-fused`` for the mask method m whose representative scores the highest auc_at_threshold (ties: the
    higher f_at_threshold); None without a scored mask method among the representatives."""
    landmark = [r for r in representatives if r.split("-", 1)[0] != baseline_method and r in scores]
    if not landmark:
        return None
    best = max(landmark, key=lambda r: (scores[r]["auc_at_threshold"], scores[r]["f_at_threshold"]))
    return f"{best.split('-', 1)[0]}-fused"


def combinations_to_drive(requested: Sequence[str], representatives: Sequence[str], scores: Mapping[str, dict],
                          baseline_method: str) -> list[str]:
    """The requested names with ``representatives`` and ``best-fused`` expanded, duplicates dropped (first wins)."""
    names: list[str] = []
    for name in requested:
        if name == "representatives":
            names += representatives
        elif name == "best-fused":
            fused = best_fused(representatives, scores, baseline_method)
            if fused is None:
                print("note: best-fused: no mask method among the representatives; skipped")
            else:
                names.append(fused)
        elif name in REFERENCES or "-" in name:
            names.append(str(name))
        else:
            raise DataError(f"navigate.combinations: {name!r} is not perfect, none, <method>-<aligner>, "
                            "representatives or best-fused")
    if not names:
        why = (" (representatives: scores.json names none, so score the study first)"
               if "representatives" in requested and not representatives else "")
        raise DataError(f"navigate.combinations={list(requested)}: nothing to run{why}")
    return list(dict.fromkeys(names))


def detector_methods(aligners: Mapping[str, Callable], baseline_method: str) -> list[str]:
    """The mask methods whose detector some aligner needs (``<method>-<aligner>`` -> aligner), in order; the
    baseline method has no detector."""
    methods = []
    for name, aligner in aligners.items():
        method, aligner_name = name.split("-", 1)
        if not getattr(aligner, "uses_detections", False):
            continue
        if method == baseline_method:
            raise DataError(f"{name}: aligner {aligner_name!r} needs detections; pair it with a mask method")
        methods.append(method)
    return list(dict.fromkeys(methods))


def fixed_latencies(table: Mapping[str, float], names: Sequence[str]) -> dict[str, float]:
    """A combination's own entry of ``table``, else ``sift`` for the SIFT-only combinations (``none-*``),
    ``landmark`` for the others; the references (perfect, none) 0."""
    out = {}
    for name in names:
        if name in table:
            out[name] = float(table[name])
        elif name in REFERENCES:
            out[name] = 0.0
        else:
            out[name] = float(table["sift"] if name.startswith("none-") else table["landmark"])
    return out


def latencies(mode, names: Sequence[str], table: Mapping[str, float], scores: Mapping[str, dict],
              scores_file: str = "scores.json") -> dict[str, float | None]:
    """Each combination's latency: ``mode`` None or ``measured``: None (each measurement's measured seconds);
    ``fixed``: :func:`fixed_latencies` of ``table``; ``scores``: the align stage's mean seconds per pair of that
    combination in ``scores`` (reproducible, and still the study's penalty of a slow method; the references get
    0); a number: that for all."""
    if mode is None or mode == "measured":
        return dict.fromkeys(names)
    if mode == "fixed":
        return fixed_latencies(table, names)
    if mode != "scores":
        try:
            seconds = float(mode)
        except (TypeError, ValueError):
            seconds = math.nan
        if not math.isfinite(seconds) or seconds < 0:
            raise DataError(f"navigate.repeat.latency_s={mode!r}: must be measured, fixed, scores or a number of "
                            "seconds >= 0, e.g. navigate.repeat.latency_s=0.05")
        return dict.fromkeys(names, seconds)
    out = {}
    for name in names:
        if name not in REFERENCES and name not in scores:
            raise DataError(f"{scores_file}: no timing for {name!r} (navigate.repeat.latency_s=scores)")
        out[name] = 0.0 if name in REFERENCES else float(scores[name]["total_s"])
    return out
