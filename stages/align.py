"""Stage `align`: every evaluation pair through one or more (method, aligner) combinations.

``python -m stages.align`` runs all combinations of ``pipeline.yaml``; ``+aligner=template`` (and/or
``+method=optflow``) narrows the run; ``-m`` sweeps through the joblib launcher. Each combination writes
``<results>/<dataset>/alignment/<method>-<aligner>.csv`` (the same file DVC's matrix stage produces) with one row per
pair: pair_id, fold, map_image, query_image, gt_px, estimate_px, error_px, ok, votes, detect_s, match_s, seconds, map_s.
The map side (map detections, and what the aligner keeps of a map image, e.g. SIFT's features) is computed once
at teach time, as a robot does: ``detect_s``, ``match_s`` and ``seconds`` are the query side of each pair, and
``map_s`` is the teach-time seconds of the pair's map image (per call: ``seconds + map_s``).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
from hydra.utils import instantiate
from omegaconf import DictConfig
from tqdm import tqdm

from landmarks.align.base import repeat, teach
from landmarks.artifacts import Combination, Layout
from landmarks.artifacts.atomic import write_csv_atomic
from landmarks.artifacts.detections import load_detections
from landmarks.artifacts.rectified import Rectified
from stages.cli import (
    StageError,
    component,
    layout_of,
    selected_combinations,
    stage_main,
    uses_detections,
)

COLUMNS = ["pair_id", "fold", "map_image", "query_image", "gt_px", "estimate_px", "error_px", "ok", "votes",
           "detect_s", "match_s", "seconds", "map_s", "rectified"]


def align_pairs(rect: Rectified, aligner, detections=None, desc: str = "align") -> pd.DataFrame:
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


def build_aligner(cfg: DictConfig, combo: Combination):
    aligner_cfg = component(cfg, "aligner", combo.aligner)
    return instantiate(aligner_cfg.impl, _convert_="all"), aligner_cfg


def run_combination(cfg: DictConfig, layout: Layout, rect: Rectified, combo: Combination) -> pd.DataFrame:
    aligner, aligner_cfg = build_aligner(cfg, combo)
    detections = None
    if uses_detections(aligner_cfg):
        if combo.method == cfg.pipeline.baseline.method:
            raise StageError(f"aligner {combo.aligner!r} needs detections; pick a mask method with +method=...")
        detections = load_detections(layout.detections_of(combo.method), rect)
    frame = align_pairs(rect, aligner, detections, desc=combo.name)
    out = layout.alignment_csv(combo.method, combo.aligner)
    if rect.eval_pairs and frame.empty:
        raise StageError(f"{combo.name}: no pair aligned; the earlier {out} is kept")
    rect.check_unchanged()  # a rectify that swapped the folder meanwhile: no CSV mixing two datasets
    write_csv_atomic(out, frame)
    undecided = int((~frame["ok"]).sum())
    if len(frame) and frame["gt_px"].isna().all():
        print(f"{combo.name}: {len(frame)} pairs aligned ({undecided} undecided), no ground truth: not scored, "
              f"{frame['seconds'].mean() * 1e3:.1f} ms/pair -> {out}")
        return frame
    print(f"{combo.name}: mean error {frame['error_px'].mean():.2f} px, median {frame['error_px'].median():.2f} px "
          f"over {len(frame)} pairs ({undecided} undecided), {frame['seconds'].mean() * 1e3:.1f} ms/pair -> {out}")
    return frame


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    combos = selected_combinations(cfg)
    if not combos:
        raise StageError("no combination matches the picked method/aligner")
    for combo in combos:
        run_combination(cfg, layout, rect, combo)


main = stage_main(run)

if __name__ == "__main__":
    main()
