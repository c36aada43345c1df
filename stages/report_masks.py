"""Report sections from the mask and detector stages: mask quality, mask sizes, training, galleries."""

from __future__ import annotations

import json

import pandas as pd

from landmarks.evaluate.tables import to_markdown


def _read_json(path):
    return json.loads(path.read_text()) if path.is_file() else None


def mask_sections(cfg, layout, figures: dict) -> list[str]:
    """Markdown lines for the masks, training and detection artifacts that exist (nothing when none does)."""
    rows, train_rows, det_lines = [], [], []
    for method in cfg.pipeline.methods:
        m = _read_json(layout.masks_of(method) / "metrics.json")
        if m:
            area = m.get("area_fraction") or {}
            rows.append({"method": method, "images": m["n_images"], "masks/image": m["masks_per_image"],
                         "s/image": m["seconds_per_image"], "area median": area.get("median"),
                         "area p90": area.get("p90"), "area > 1/3": m.get("area_fraction_over_third"),
                         "precision (static)": m.get("precision"), "recall (static)": m.get("recall"),
                         "on dynamic": m.get("dynamic_fraction")})
            gallery = layout.masks_of(method) / "gallery.png"
            if gallery.is_file():
                figures[str(gallery.relative_to(layout.root))] = gallery.read_bytes()
        t = _read_json(layout.model_of(method) / "metrics.json")
        for fold, r in (t or {}).items():
            f = r.get("final", {})
            train_rows.append({"method": method, "fold": fold, "train images": r["n_train"], "val images": r["n_val"],
                               "epochs": r["epochs"], "s/epoch": r["seconds_per_epoch"],
                               "bbox mAP": f.get("bbox_map"), "segm mAP": f.get("segm_map"),
                               "bbox mAP@0.5": f.get("bbox_map_50"), "segm mAP@0.5": f.get("segm_map_50")})
        det_gallery = layout.detections_of(method) / "gallery.png"
        if det_gallery.is_file():
            key = str(det_gallery.relative_to(layout.root))
            figures[key] = det_gallery.read_bytes()
            det_lines += [f"### {method}", "", f"![detections {method}]({key})", ""]
    lines = []
    if rows:
        has_quality = any(r["precision (static)"] is not None for r in rows)
        frame = pd.DataFrame(rows).set_index("method")
        if not has_quality:
            frame = frame.drop(columns=["precision (static)", "recall (static)", "on dynamic"])
        lines += ["## Generated masks", "",
                  "Masks per training image, seconds per image, mask area as a fraction of the image"
                  + (", and quality against the world's ground-truth labels (precision: share of mask area on static "
                     "structures; recall: share of the upper half's static area covered; on dynamic: share of mask "
                     "area on cars and people)." if has_quality else "."), "",
                  to_markdown(frame), ""]
        for method in cfg.pipeline.methods:
            key = f"{layout.names['masks']}/{method}/gallery.png"
            if key in figures:
                lines += [f"![masks {method}]({key})", ""]
    if train_rows:
        lines += ["## Detector training (validation mAP, COCO-style)", "", to_markdown(pd.DataFrame(train_rows).set_index("method")), ""]
    if det_lines:
        lines += ["## Detections on map | query pairs", ""] + det_lines
    return lines
