"""Stage `align`: every evaluation pair through one or more (method, aligner) combinations.

``python -m stages.align`` runs all combinations of ``pipeline.yaml``; ``+aligner=template`` (and/or
``+method=optflow``) narrows the run; ``-m`` sweeps through the joblib launcher. Each combination writes
``<results>/<dataset>/alignment/<method>-<aligner>.csv`` (the same file DVC's matrix stage produces) with one row per
pair: pair_id, fold, map_image, query_image, gt_px, estimate_px, error_px, ok, votes, detect_s, match_s, seconds.
Map detections are computed once at teach time, so ``detect_s`` is the query image's inference time only.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
from hydra.utils import instantiate
from omegaconf import DictConfig
from tqdm import tqdm

from stages.combos import Combination, component, selected_combinations, uses_detections
from stages.common import Layout, StageError, stage_main, write_csv_atomic
from stages.detections_io import load_detections
from stages.rectified import Rectified

COLUMNS = ["pair_id", "fold", "map_image", "query_image", "gt_px", "estimate_px", "error_px", "ok", "votes",
           "detect_s", "match_s", "seconds"]


def align_pairs(rect: Rectified, aligner, detections=None, desc: str = "align") -> pd.DataFrame:
    """Run ``aligner`` on every evaluation pair; ``detections`` maps fold -> image id -> (Detections, seconds)."""
    fold_of = rect.fold_of_pair()
    images: dict[str, np.ndarray] = {}  # a map image serves many pairs: read and pyramid it once
    rows = []
    for pair in tqdm(rect.eval_pairs, desc=desc, unit="pair", leave=False):
        for image_id in (pair.map_id, pair.query_id):
            if image_id not in images:
                images[image_id] = rect.eval_image(image_id)
        map_img, query_img = images[pair.map_id], images[pair.query_id]
        map_det = query_det = None
        detect_s = 0.0
        if detections is not None:
            fold = detections[fold_of[pair.pair_id]]
            map_det, _ = fold[pair.map_id]
            query_det, detect_s = fold[pair.query_id]
        t0 = time.perf_counter()
        result = aligner(map_img, query_img, map_det, query_det)
        match_s = time.perf_counter() - t0
        estimate = float(result.shift_px)
        rows.append({
            "pair_id": pair.pair_id, "fold": fold_of[pair.pair_id],
            "map_image": pair.map_id, "query_image": pair.query_id,
            "gt_px": pair.gt_px, "estimate_px": estimate, "error_px": abs(estimate - pair.gt_px),
            "ok": bool(result.ok), "votes": int(result.votes),
            "detect_s": detect_s, "match_s": match_s, "seconds": detect_s + match_s,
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
    layout = Layout.of(cfg)
    rect = Rectified.open(layout.rectified)
    combos = selected_combinations(cfg)
    if not combos:
        raise StageError("no combination matches the picked method/aligner")
    for combo in combos:
        run_combination(cfg, layout, rect, combo)


main = stage_main(run)

if __name__ == "__main__":
    main()
