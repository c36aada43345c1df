"""The align stage's results: one CSV per combination and seed, its seconds in a CSV of their own
(``Layout.alignment_timing_csv``: the estimates' file then has the same bytes on every run); read back together as
frames, or every seed's as one ``Runs``."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from landmarks.artifacts.atomic import write_csv_atomic
from landmarks.artifacts.errors import ArtifactError
from landmarks.artifacts.layout import Combination, Layout
from landmarks.artifacts.rectified import PAIRS_CSV, Rectified
from landmarks.artifacts.timings import ALIGNMENT_TIMING_COLUMNS as TIMING_COLUMNS
from landmarks.types.runs import Runs


def _align_command(rect: Rectified | None, layout: Layout, name: str, seed: int) -> str:
    """The command that rebuilds combination ``name``'s alignment of ``seed`` (the baseline's has no seed), with
    ``rect``'s dataset arguments (none without ``rect``)."""
    method, aligner = name.split("-", 1)
    args = [f"+method={method}", f"+aligner={aligner}", *([] if method == layout.baseline_method else [f"seed={seed}"])]
    return rect.command("stages.align", *args) if rect is not None else " ".join(["python -m stages.align", *args])


def write_alignment(layout: Layout, combo: Combination, frame: pd.DataFrame) -> tuple:
    """``frame`` (``landmarks.align.pairs.align_pairs``'s table) as the combination's alignment CSV, without the
    timing columns, and those columns (with ``pair_id``) as its timing CSV; returns both paths. The timings are
    written first: a reader never finds new estimates beside old seconds."""
    timing = [c for c in TIMING_COLUMNS if c in frame.columns]
    out, timing_out = layout.alignment_csv(combo.method, combo.aligner), layout.alignment_timing_csv(combo.method,
                                                                                                     combo.aligner)
    write_csv_atomic(timing_out, frame[["pair_id", *timing]])
    write_csv_atomic(out, frame.drop(columns=timing))
    return out, timing_out


def load_alignments(layout: Layout, combos: list[Combination], rect: Rectified | None = None
                    ) -> dict[str, pd.DataFrame]:
    """Alignment frames of those ``combos`` that have a file for ``layout``'s seed, keyed by combination name, in
    the order given; each with its timing columns where its timing CSV exists (one line naming it and the command
    that rebuilds both, with ``rect``'s dataset arguments, when that file does not cover the same pairs)."""
    frames = {}
    for combo in combos:
        path = layout.alignment_csv(combo.method, combo.aligner)
        if path.is_file():
            frame = pd.read_csv(path, dtype={"map_image": str, "query_image": str})
            timing_path = layout.alignment_timing_csv(combo.method, combo.aligner)
            if timing_path.is_file() and not set(TIMING_COLUMNS) & set(frame.columns):
                timing = pd.read_csv(timing_path)
                if sorted(timing["pair_id"].tolist()) != sorted(frame["pair_id"].tolist()):
                    raise ArtifactError(f"{timing_path}: timings of other pairs than {path}; re-run "
                                        f"`{_align_command(rect, layout, combo.name, layout.seed)}`")
                frame = frame.merge(timing, on="pair_id", how="left", sort=False)
            frame.attrs["path"] = path
            frames[combo.name] = frame
    return frames


def check_provenance(frames: dict[str, pd.DataFrame], rect: Rectified, command_of=None) -> None:
    """Every alignment must have been made from the current rectified artifact (its identity in the ``rectified``
    column): a stale alignment against a newer rectify is refused, not scored against the new ground truth.
    ``command_of(name)``: the command that rebuilds combination ``name``'s file (default: the align stage's)."""
    if rect.identity is None:
        return
    for name, frame in frames.items():
        recorded = frame["rectified"].dropna().astype(str).unique().tolist() if "rectified" in frame else []
        if recorded != [rect.identity]:
            path = frame.attrs.get("path", name)
            rect.check_made_from(path, recorded[0] if len(recorded) == 1 else None,
                                 command_of(name) if command_of is not None else "python -m stages.align")


def check_scores_provenance(scores: dict[str, dict], rect: Rectified, path) -> None:
    """The scores (``scores.json`` at ``path``) must have been computed from the current rectified artifact: a report
    of stale scores against newer ground truth is refused in one line."""
    for name, entry in scores.items():
        rect.check_made_from(f"{path} ({name})", entry.get("rectified"), "python -m stages.score")


def check_settings(frames: dict[str, pd.DataFrame], expected: Mapping[str, str], command_of) -> None:
    """Every alignment must have been made with the aligner settings composed now (``expected``: combination ->
    ``settings_hash`` of its aligner's ``impl``; the ``settings`` column the align stage records): otherwise one
    line naming the file, both hashes and ``command_of(name)``, the command that rebuilds it. A file that records
    no settings (written before they were recorded) gets a note."""
    for name, frame in frames.items():
        if name not in expected:
            continue
        path = frame.attrs.get("path", name)
        if "settings" not in frame:
            print(f"note: {path} records no aligner settings; `{command_of(name)}` rebuilds it with them")
            continue
        recorded = frame["settings"].dropna().astype(str).unique().tolist()
        if recorded != [expected[name]]:
            raise ArtifactError(f"{path}: aligned with other settings of its aligner ({', '.join(recorded) or 'none'})"
                                f" than conf/ composes now ({expected[name]}); re-run `{command_of(name)}`")


def check_same_pairs(frames: dict[str, pd.DataFrame], expected: list[int], command_of=None) -> None:
    """Every combination must be scored on exactly the dataset's evaluation pairs (no silently partial file): one
    line naming the file and ``command_of(name)``, the command that rebuilds it."""
    for name, frame in frames.items():
        got = frame["pair_id"].tolist()
        if sorted(got) != sorted(expected):
            path = frame.attrs.get("path", f"alignment of {name}")
            other = len(set(got) - set(expected))
            what = f"{len(frame)} rows" + (f" ({other} of pairs that are not evaluation pairs)" if other else "")
            rerun = command_of(name) if command_of is not None else "python -m stages.align"
            raise ArtifactError(f"{path}: {what} for the {len(expected)} evaluation pairs; re-run `{rerun}`")


def load_runs(layout: Layout, rect: Rectified, combos: list[Combination], seeds: list[int],
              settings: Mapping[str, str] | None = None) -> Runs:
    """Every one of ``combos`` aligned for every one of ``seeds``, rows in seed order, pairs in pair order.

    ``settings`` (combination -> the ``settings_hash`` of its aligner now): every file must record those
    (:func:`check_settings`).

    A pair's place is its map image's place (``Rectified.records``). A combination missing for some seed is left
    out (with a note). Per-pair ``condition`` labels are taken from ``pairs.csv`` or, failing that, from the
    alignment files, when either has such a column.
    """
    seeds = [int(s) for s in seeds]
    pairs = rect.eval_pairs
    ids = [p.pair_id for p in pairs]
    per_seed = []
    for seed in seeds:
        seed_layout = layout.for_seed(seed)
        frames = load_alignments(seed_layout, combos, rect)

        def command_of(name: str, seed: int = seed, seed_layout: Layout = seed_layout) -> str:
            return _align_command(rect, seed_layout, name, seed)

        check_provenance(frames, rect, command_of)
        if settings is not None:
            check_settings(frames, settings, command_of)
        check_same_pairs(frames, ids, command_of)
        per_seed.append({k: f.set_index("pair_id").loc[ids] for k, f in frames.items()})
    names = [n for n in per_seed[0] if all(n in f for f in per_seed)] if per_seed else []
    for n in dict.fromkeys(n for f in per_seed for n in f):
        if n not in names:
            print(f"note: {n} is not aligned for every seed of pipeline.seeds {seeds}; left out")
    if not names:
        run = (rect.command("stages.align", f"seed={seeds[0]}") if len(seeds) == 1 else
               rect.command("stages.align", "-m", f"seed={','.join(map(str, seeds))}"))
        raise ArtifactError(f"{layout.root}: no alignment results for seeds {seeds}; run `{run}` first")

    def stack(name: str, col: str) -> np.ndarray:
        return np.stack([f[name][col].to_numpy() for f in per_seed])

    seconds = {n: {c: stack(n, c).astype(float) for c in TIMING_COLUMNS if all(c in f[n] for f in per_seed)}
               for n in names}
    conditions = None
    table = pd.read_csv(rect.root / PAIRS_CSV)
    if "condition" in table.columns:
        conditions = table.set_index("pair_id").loc[ids, "condition"].astype(str).to_numpy()
    elif "condition" in per_seed[0][names[0]].columns:
        conditions = per_seed[0][names[0]]["condition"].astype(str).to_numpy()
    # The ground truth is the rectified pairs' (pairs.csv), never the copy in an alignment CSV's gt_px column.
    return Runs(
        seeds=seeds,
        gt=np.array([p.gt_px for p in pairs], dtype=float),
        places=np.array([rect.record_by_id[p.map_id].place for p in pairs]),
        estimate={n: stack(n, "estimate_px").astype(float) for n in names},
        ok={n: stack(n, "ok").astype(bool) for n in names},
        seconds=seconds,
        conditions=conditions,
    )
