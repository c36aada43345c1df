"""Seconds, kept apart from the results they time.

A stage's seconds differ on every run, so a file that holds them changes its hash on every run: no two runs, and no
two machines, would agree on ``dvc.lock``. Every stage therefore writes its results and its seconds to separate files
(the ``timing`` entries of ``pipeline.layout`` and :class:`~landmarks.artifacts.layout.Layout`'s ``*_timing``
paths); the readers put them back together where a table needs both. :func:`split` and :func:`merged` are the two
halves, :func:`read_timing` reads one timing file.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path

from landmarks.artifacts.errors import ArtifactError

# What the score stage's entries time (landmarks.evaluate: seconds_per_pair and score_runs): timings.json's keys.
SCORE_TIMING_KEYS = ("detection_s", "matching_s", "total_s", "fps", "per_pair_s", "map_s", "per_call_s")
MASK_TIMING_KEYS = ("seconds_per_image",)
TRAINING_TIMING_KEYS = ("seconds_per_epoch",)
# An alignment table's per-pair seconds (landmarks.align.pairs): the timing CSV's columns besides pair_id.
ALIGNMENT_TIMING_COLUMNS = ("detect_s", "match_s", "seconds", "map_s")


def split(doc: Mapping, keys: Iterable[str]) -> tuple[dict, dict]:
    """``doc`` without ``keys``, and ``keys``' values (those present)."""
    keys = set(keys)
    return ({k: v for k, v in doc.items() if k not in keys}, {k: v for k, v in doc.items() if k in keys})


def split_each(docs: Mapping[str, Mapping], keys: Iterable[str]) -> tuple[dict, dict]:
    """:func:`split` of every entry of ``docs`` (one per combination, or per fold)."""
    keys = tuple(keys)
    parts = {name: split(doc, keys) for name, doc in docs.items()}
    return {n: p[0] for n, p in parts.items()}, {n: p[1] for n, p in parts.items()}


def merged(docs: Mapping[str, Mapping], timings: Mapping[str, Mapping] | None) -> dict:
    """Each entry of ``docs`` with its timings (``None`` timings: the entries as they are)."""
    timings = timings or {}
    return {name: {**doc, **timings.get(name, {})} for name, doc in docs.items()}


# The stages whose timing files are ``<timing>/<stage>/<method>.json`` (Layout.masks_timing, training_timing,
# detections_timing); the last two under a seed's folder, ``<seeds>/<seed>/<timing>/<stage>/``.
_TIMED_STAGES = {"generate_masks": False, "train": True, "infer": True}


def timing_command(path: Path) -> str:
    """The command that rewrites the timing file ``path``, as far as its place in the layout tells (the stage, the
    method, the seed; the dataset's arguments are the caller's): what :func:`read_timing` suggests by default."""
    path = Path(path)
    stage = path.parent.name
    if stage in _TIMED_STAGES:
        args = [f"+method={path.stem}"]
        if _TIMED_STAGES[stage] and path.parents[2].name.isdigit():
            args.append(f"seed={path.parents[2].name}")
        return " ".join([f"python -m stages.{stage}", *args])
    return "python -m stages.score"  # timings.json, beside scores.json


def read_timing(path: Path, command: str | None = None) -> dict | None:
    """A timing file's JSON, or None where it is absent (a run that timed nothing, or an older one); one line naming
    the file and ``command``, the one that rewrites it (default: :func:`timing_command`), when it is unreadable."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except ValueError as exc:
        raise ArtifactError(f"{path}: unreadable timings ({exc}); re-run `{command or timing_command(path)}`") from None


def read_scores(scores_path: Path, timings_path: Path, command: str = "python -m stages.score") -> dict:
    """``scores.json`` with each combination's timings (``timings.json``, the score stage's other file) merged back,
    as the report and the navigation plan read them. The caller has checked that ``scores_path`` exists.
    ``command``: the score stage's command for this dataset, which an unreadable file's line suggests."""
    try:
        scores = json.loads(Path(scores_path).read_text())
    except ValueError as exc:
        raise ArtifactError(f"{scores_path}: unreadable scores ({exc}); re-run `{command}`") from None
    return merged(scores, read_timing(timings_path, command))
