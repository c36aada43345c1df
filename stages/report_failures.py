"""Report section: the failure viewer (the pairs with the largest errors and typical ones, per representative).

Each representative gets ``figures/failures/<combination>-largest.png`` and ``-typical.png`` (map | query at the
evaluation width, true shift green, estimate red, detections outlined; see ``landmarks.evaluate.viewer``), embedded
in report.html like every figure.
"""

from __future__ import annotations

import numpy as np

from landmarks.artifacts.detections import load_detections
from landmarks.data.imageio import encode_png
from landmarks.evaluate.viewer import pair_caption, pair_panel, pick_pairs, stack_panels


def _detections(cfg, layout, rect, method: str):
    folder = layout.detections_of(method)
    if method == cfg.pipeline.baseline.method or not folder.is_dir():
        return None
    return load_detections(folder, rect)


def _panels(frame, rows, rect, detections, images: dict) -> list[np.ndarray]:
    panels = []
    for i in rows:
        r = frame.iloc[int(i)]
        sides = []
        for image_id in (r["map_image"], r["query_image"]):
            if image_id not in images:
                images[image_id] = rect.eval_image(image_id)
            masks = None
            if detections is not None:
                masks = detections[int(r["fold"])][image_id][0].masks
            sides.append((images[image_id], masks))
        gt = float(r["gt_px"])
        panels.append(pair_panel(sides[0][0], sides[1][0], gt_px=gt, estimate_px=float(r["estimate_px"]),
                                 map_masks=sides[0][1], query_masks=sides[1][1],
                                 caption=pair_caption(int(r["pair_id"]), r["map_image"], r["query_image"], gt,
                                                      float(r["estimate_px"]))))
    return panels


def failure_sections(cfg, layout, rect, frames: dict, combinations: list[str], figures: dict) -> list[str]:
    """Markdown lines of the viewer for ``combinations``; adds its PNGs to ``figures`` (key: path under the
    dataset's results folder)."""
    viewer = cfg.report.viewer
    width = int(rect.meta["eval_width"])
    if rect.meta.get("has_ground_truth", True):
        intro = (f"Per representative: the {viewer.largest} pairs with the largest errors and {viewer.typical} "
                 f"typical pairs (sampled between the error quartiles), map | query at {width} px wide. White: a "
                 "reference column of the map image; green: where it truly is in the query (ground truth); red: "
                 "where the aligner put it. Detections are outlined.")
    else:
        intro = (f"No ground truth, so no errors: a sample of {viewer.typical} pairs per combination shown, map | "
                 f"query at {width} px wide. White: a reference column of the map image; red: where the aligner put "
                 "it in the query. Detections are outlined.")
    lines = ["## Failure viewer", "", intro, ""]
    images: dict[str, np.ndarray] = {}
    for combo in combinations:
        frame = frames[combo].reset_index(drop=True)
        # The ground truth of the rectified pairs, never the copy in the alignment CSV (a corrected ground truth).
        frame["gt_px"] = frame["pair_id"].map({p.pair_id: p.gt_px for p in rect.pairs}).astype(float)
        errors = (frame["estimate_px"] - frame["gt_px"]).abs().to_numpy(dtype=float)
        largest, typical = pick_pairs(errors, viewer.largest, viewer.typical, seed=viewer.seed)
        detections = _detections(cfg, layout, rect, combo.split("-", 1)[0])
        lines += [f"### {combo}", ""]
        for kind, rows in (("largest", largest), ("typical", typical)):
            if len(rows) == 0:
                continue
            key = f"{layout.names['figures']}/failures/{combo}-{kind}.png"
            figures[key] = encode_png(stack_panels(_panels(frame, rows, rect, detections, images)))
            title = "largest errors" if kind == "largest" else "typical pairs"
            lines += [f"{title}:", "", f"![{combo} {title}]({key})", ""]
    return lines


def write_unscored_report(cfg, layout, rect, scores: dict, frames: dict) -> None:
    """The report of a dataset without ground truth: what was aligned and how fast, and a sample of pairs with
    their estimates (per method, the combination that decided most pairs, and the baseline)."""
    import pandas as pd

    from landmarks.artifacts.atomic import (
        atomic_dir,
        write_bytes_atomic,
        write_json_atomic,
        write_text_atomic,
    )
    from landmarks.evaluate.html import markdown_to_html
    from landmarks.evaluate.tables import to_markdown

    meta = rect.meta
    table = pd.DataFrame([{"combination": k, "pairs": s.n_pairs, "undecided": s.n_undecided,
                           "ms/pair": round(1e3 * s.total_s, 1), "pairs/s": round(s.fps, 2)}
                          for k, s in scores.items()]).set_index("combination")
    baseline = f"{cfg.pipeline.baseline.method}-{cfg.pipeline.baseline.aligner}"
    best: dict[str, str] = {}
    for k, s in scores.items():
        if k != baseline and (s.method not in best or s.n_undecided < scores[best[s.method]].n_undecided):
            best[s.method] = k
    shown = [k for k in [baseline, *best.values()] if k in frames]
    figures: dict[str, bytes] = {}
    lines = [f"# Alignment report: {meta['dataset']}", "",
             f"- dataset: {meta['n_images']} images ({meta['n_places']} places x {meta['n_traversals']} traversals), "
             f"{meta['n_eval_pairs']} evaluation pairs, aligned at {int(meta['eval_width'])} px wide",
             "- no ground truth was given: the pairs were aligned, not scored (no errors, failures or statistics; "
             "add a ground-truth file to score them)", "",
             "## Pairs aligned per combination", "", to_markdown(table), ""]
    lines += failure_sections(cfg, layout, rect, frames, shown, figures)
    with atomic_dir(layout.root / layout.names["figures"]) as out:
        for key, data in figures.items():
            write_bytes_atomic(out / key.split("/", 1)[1], data)
    md = "\n".join(lines)
    write_text_atomic(layout.report, md)
    write_text_atomic(layout.report.with_suffix(".html"), markdown_to_html(md, figures, f"report {meta['dataset']}"))
    write_json_atomic(layout.root / "stats.json", {"ground_truth": False, "representatives": []})
    print(f"report -> {layout.report} (+ .html): no ground truth was given, {len(shown)} combinations shown")
