"""Every evaluation pair of a rectified dataset through one aligner: the align stage's table.

The map side of the work (map detections, and what the aligner keeps of a map image, e.g. SIFT's keypoints and
descriptors) is computed once per map image at teach time, as a robot does: ``detect_s``, ``match_s`` and
``seconds`` are the query side of each pair, ``map_s`` the teach-time seconds of the pair's map image (per call:
``seconds + map_s``).
"""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np
import pandas as pd
from tqdm import tqdm

from landmarks.align.base import repeat, teach
from landmarks.data.records import Pair


class EvaluationPairs(Protocol):
    """What the pair loop reads of a rectified dataset (``landmarks.artifacts.rectified.Rectified``)."""

    eval_pairs: list[Pair]
    identity: str | None

    def fold_of_pair(self) -> dict[int, int]: ...

    def eval_image(self, image_id: str) -> np.ndarray: ...


COLUMNS = ["pair_id", "fold", "map_image", "query_image", "gt_px", "estimate_px", "error_px", "ok", "votes",
           "detect_s", "match_s", "seconds", "map_s", "rectified"]


def align_pairs(rect: EvaluationPairs, aligner, detections=None, desc: str = "align") -> pd.DataFrame:
    """Run ``aligner`` on every evaluation pair; ``detections`` maps fold -> image id -> (Detections, seconds).

    The map side of the work (detections, and whatever the aligner keeps of a map image: SIFT's keypoints and
    descriptors) is done once per map image, at teach time as on the robot, and timed apart (``map_s``); the
    per-pair columns count the query side only."""
    fold_of = rect.fold_of_pair()
    images: dict[str, np.ndarray] = {}  # a map image serves many pairs: read and pyramid it once
    taught: dict[tuple[int, str], tuple[object, float]] = {}
    rows = []
    for pair in tqdm(rect.eval_pairs, desc=desc, unit="pair", leave=False):
        for image_id in (pair.map_id, pair.query_id):
            if image_id not in images:
                images[image_id] = rect.eval_image(image_id)
        fold_index = fold_of[pair.pair_id]
        map_det = query_det = None
        detect_s = 0.0
        if detections is not None:
            fold = detections[fold_index]
            map_det, _ = fold[pair.map_id]
            query_det, detect_s = fold[pair.query_id]
        key = (fold_index, pair.map_id)
        if key not in taught:
            t0 = time.perf_counter()
            taught[key] = teach(aligner, images[pair.map_id], map_det), time.perf_counter() - t0
        map_side, map_s = taught[key]
        t0 = time.perf_counter()
        result = repeat(aligner, map_side, images[pair.query_id], query_det)
        match_s = time.perf_counter() - t0
        estimate = float(result.shift_px)
        rows.append({
            "pair_id": pair.pair_id, "fold": fold_index,
            "map_image": pair.map_id, "query_image": pair.query_id,
            "gt_px": pair.gt_px, "estimate_px": estimate, "error_px": abs(estimate - pair.gt_px),
            "ok": bool(result.ok), "votes": int(result.votes),
            "detect_s": detect_s, "match_s": match_s, "seconds": detect_s + match_s, "map_s": map_s,
            "rectified": rect.identity,
        })
    return pd.DataFrame(rows, columns=COLUMNS)


def alignment_line(name: str, frame: pd.DataFrame, out) -> str:
    """The line the stage prints for one combination's table written to ``out``."""
    undecided = int((~frame["ok"]).sum())
    if frame.empty:
        return f"{name}: aligned 0 pairs; no ground truth to score -> {out}"
    per_pair = f"{frame['seconds'].mean() * 1e3:.1f} ms/pair -> {out}"
    if frame["gt_px"].isna().all():
        return f"{name}: aligned {len(frame)} pairs ({undecided} undecided); no ground truth to score, {per_pair}"
    return (f"{name}: mean error {frame['error_px'].mean():.2f} px, median {frame['error_px'].median():.2f} px "
            f"over {len(frame)} pairs ({undecided} undecided), {per_pair}")
