"""Stage `score`: errors, CDFs, failure rates and timings of every combination aligned on a dataset.

Reads ``<results>/<dataset>/alignment/*.csv`` for the pipeline's combinations and writes ``scores.json`` (keyed by
``<method>-<aligner>``; DVC metrics) and ``cdf.csv`` (long format: combination, error_px, cdf; a DVC plot).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from landmarks.evaluate.errors import cdf_on_grid, score, unscored

from stages.combos import all_combinations, selected_combinations
from stages.common import Layout, StageError, stage_main, write_csv_atomic, write_json_atomic
from stages.rectified import Rectified

CDF_CSV = "cdf.csv"


def load_alignments(cfg: DictConfig, layout: Layout) -> dict[str, pd.DataFrame]:
    """Alignment frames of the pipeline's combinations that exist, keyed by combination name, pipeline order.

    A combination picked on the command line (``+aligner=sift_study``) is included too, when it has a file."""
    combos = list(dict.fromkeys(all_combinations(cfg) + selected_combinations(cfg)))
    frames = {}
    for combo in combos:
        path = layout.alignment_csv(combo.method, combo.aligner)
        if path.is_file():
            frames[combo.name] = pd.read_csv(path, dtype={"map_image": str, "query_image": str})
    return frames


def check_same_pairs(frames: dict[str, pd.DataFrame], expected: list[int]) -> None:
    """Every combination must be scored on exactly the dataset's evaluation pairs (no silently partial file)."""
    for name, frame in frames.items():
        if sorted(frame["pair_id"].tolist()) != sorted(expected):
            raise StageError(f"alignment of {name}: {len(frame)} rows for {len(expected)} evaluation pairs; re-run align")


def run(cfg: DictConfig) -> None:
    layout = Layout.of(cfg)
    rect = Rectified.open(layout.rectified)
    width = float(rect.meta["eval_width"])
    frames = load_alignments(cfg, layout)
    if not frames:
        raise StageError(f"{layout.alignment}: no alignment results; run `python -m stages.align` first")
    check_same_pairs(frames, [p.pair_id for p in rect.eval_pairs])
    scaling = dict(threshold_px=cfg.score.failure_px, width=width, reference_width=cfg.score.reference_width)
    scores = {}
    cdf_rows = []
    if not rect.meta.get("has_ground_truth", True):
        for name, f in frames.items():
            s = unscored(f["estimate_px"], combination=name, ok=f["ok"].astype(bool), detection_s=f["detect_s"],
                         matching_s=f["match_s"], **scaling)
            scores[name] = {**s.to_dict(), "ground_truth": False, "mean_error_fraction": None,
                            "median_error_fraction": None}
            print(f"{name:28s} {s.n_pairs} pairs aligned ({s.n_undecided} undecided), not scored  "
                  f"{1e3 * s.total_s:7.1f} ms/pair")
        print(f"no ground truth was given for {rect.meta['dataset']}: the pairs were aligned, not scored")
        write_json_atomic(layout.scores, scores)
        write_csv_atomic(layout.root / CDF_CSV, pd.DataFrame(columns=["combination", "error_px", "cdf"]))
        return
    for name, f in frames.items():
        s = score(f["estimate_px"], f["gt_px"], combination=name, ok=f["ok"].astype(bool),
                  detection_s=f["detect_s"], matching_s=f["match_s"], **scaling)
        d = s.to_dict()
        d["mean_error_fraction"] = None if d["mean_error_px"] is None else d["mean_error_px"] / width
        d["median_error_fraction"] = None if d["median_error_px"] is None else d["median_error_px"] / width
        scores[name] = d
        grid, cdf = cdf_on_grid(np.abs(f["estimate_px"] - f["gt_px"]), max_t_px=cfg.score.cdf_max_px,
                                step_px=cfg.score.cdf_step_px, width=width, reference_width=cfg.score.reference_width)
        cdf_rows += [{"combination": name, "error_px": float(t), "cdf": float(c)} for t, c in zip(grid, cdf)]
        print(f"{name:28s} mean {s.mean_error_px:7.2f} px  median {s.median_error_px:6.2f} px  "
              f"failures {100 * s.failure_rate:5.1f} %  {1e3 * s.total_s:7.1f} ms/pair")
    write_json_atomic(layout.scores, scores)
    write_csv_atomic(layout.root / CDF_CSV, pd.DataFrame(cdf_rows))


main = stage_main(run)

if __name__ == "__main__":
    main()
