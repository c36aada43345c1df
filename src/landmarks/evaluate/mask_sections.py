"""Report sections from the mask and detector stages: mask quality, mask sizes, detector training, galleries.

The metrics and galleries come in as values (:class:`MethodArtifacts`, read by
:func:`landmarks.evaluate.report_inputs.read_method_artifacts`); nothing here reads a file.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from landmarks.evaluate.tables import to_markdown


@dataclass(frozen=True)
class MethodArtifacts:
    """What the generate_masks, train and infer stages left for one mask method.

    ``masks`` and ``training`` are the masks and models folders' metrics (None where absent), ``masks_timing`` and
    ``training_timing`` the two stages' timing files (``seconds_per_image``; fold -> ``seconds_per_epoch``),
    ``world_labels`` the infer stage's scores against the world's labels (condition -> figures); the galleries are
    ``(path under the dataset folder, PNG bytes)`` pairs (None where absent).
    """

    method: str
    masks: dict | None = None
    training: dict | None = None
    masks_timing: dict | None = None
    training_timing: dict | None = None
    mask_gallery: tuple[str, bytes] | None = None
    detection_gallery: tuple[str, bytes] | None = None
    world_labels: dict | None = None


def _mask_row(method: str, m: dict) -> dict:
    area = m.get("area_fraction") or {}
    return {"method": method, "images": m["n_images"], "masks/image": m["masks_per_image"],
            "area median": area.get("median"), "area p90": area.get("p90"),
            "area > 1/3": m.get("area_fraction_over_third"), "precision (static)": m.get("precision"),
            "recall (static)": m.get("recall"), "on dynamic": m.get("dynamic_fraction"),
            "instance recall": m.get("instance_recall"),
            **{f"instance recall, {c}": v for c, v in (m.get("instance_recall_by_condition") or {}).items()}}


def _world_rows(method: str, scores: dict) -> list[dict]:
    return [{"method": method, "images": c, "n": r.get("n_images"), "detections/image": r.get("detections_per_image"),
             "segm mAP": r.get("segm_map"), "instance recall": r.get("recall"), "area on static": r.get("on_static"),
             "area on dynamic": r.get("on_dynamic")} for c, r in scores.items() if r.get("n_images")]


def _training_rows(method: str, t: dict) -> list[dict]:
    rows = []
    for fold, r in t.items():
        f = r.get("final", {})
        rows.append({"method": method, "fold": fold, "train images": r["n_train"], "val images": r["n_val"],
                     "epochs": r["epochs"], "bbox mAP": f.get("bbox_map"),
                     "segm mAP": f.get("segm_map"), "bbox mAP@0.5": f.get("bbox_map_50"),
                     "segm mAP@0.5": f.get("segm_map_50")})
    return rows


def mask_sections(artifacts: list[MethodArtifacts], figures: dict) -> list[str]:
    """Markdown lines for the methods' artifacts that exist (nothing when none does), in the order given; adds the
    galleries it shows to ``figures`` (key: path under the dataset folder)."""
    rows, train_rows, det_lines, mask_galleries, world_rows = [], [], [], [], []
    for a in artifacts:
        world_rows += _world_rows(a.method, a.world_labels or {})
        if a.masks:
            rows.append(_mask_row(a.method, a.masks))
            if a.mask_gallery is not None:
                figures[a.mask_gallery[0]] = a.mask_gallery[1]
                mask_galleries += [f"![masks {a.method}]({a.mask_gallery[0]})", ""]
        train_rows += _training_rows(a.method, a.training or {})
        if a.detection_gallery is not None:
            key = a.detection_gallery[0]
            figures[key] = a.detection_gallery[1]
            det_lines += [f"### {a.method}", "", f"![detections {a.method}]({key})", ""]
    lines = []
    if rows:
        has_quality = any(r["precision (static)"] is not None for r in rows)
        frame = pd.DataFrame(rows).set_index("method")
        if not has_quality:
            frame = frame.drop(columns=[c for c in frame.columns if "static" in c or "dynamic" in c or "instance" in c])
        lines += ["## Generated masks", "",
                  "Masks per training image, mask area as a fraction of the image"
                  + (", and quality against the world's ground-truth labels (precision: share of mask area on static "
                     "structures; recall: share of the upper half's static area covered; on dynamic: share of mask "
                     "area on cars and people; instance recall: share of the world's static instances in the upper "
                     "half matched one-to-one by a mask of IoU >= 0.5, over all images and per condition)."
                     if has_quality else "."), "",
                  to_markdown(frame), ""]
        lines += mask_galleries
    if train_rows:
        lines += ["## Detector training (validation mAP, COCO-style)", "",
                  to_markdown(pd.DataFrame(train_rows).set_index("method")), ""]
    if world_rows:
        lines += ["## Detections against the world's labels", "",
                  "Each fold's detector on its evaluation images, scored against the world's static instances (every "
                  "building, pole, tree and the skyline): COCO mask mAP, one-to-one instance recall at mask IoU 0.5, "
                  "and the shares of detected area on static structure and on cars and people; over all images and "
                  "per condition (the infer stage's world_labels.json).", "",
                  to_markdown(pd.DataFrame(world_rows).set_index("method")), ""]
    if det_lines:
        lines += ["## Detections on map | query pairs", ""] + det_lines
    return lines


def stage_timing_sections(artifacts: list[MethodArtifacts]) -> list[str]:
    """``timing.md``'s lines for the mask and training stages: seconds per image of mask generation, seconds per
    epoch of each fold's training (nothing when no timing file exists)."""
    rows = [{"method": a.method, "masks: s/image": (a.masks_timing or {}).get("seconds_per_image"),
             **{f"train {fold}: s/epoch": t.get("seconds_per_epoch") for fold, t in (a.training_timing or {}).items()}}
            for a in artifacts if a.masks_timing or a.training_timing]
    if not rows:
        return []
    return ["## Mask generation and detector training", "", to_markdown(pd.DataFrame(rows).set_index("method")), ""]
