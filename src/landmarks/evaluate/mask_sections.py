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
    ``training_timing`` the two stages' timing files (``seconds_per_image``; fold -> ``seconds_per_epoch``); the
    galleries are ``(path under the dataset folder, PNG bytes)`` pairs (None where absent).
    """

    method: str
    masks: dict | None = None
    training: dict | None = None
    masks_timing: dict | None = None
    training_timing: dict | None = None
    mask_gallery: tuple[str, bytes] | None = None
    detection_gallery: tuple[str, bytes] | None = None


def _mask_row(method: str, m: dict) -> dict:
    area = m.get("area_fraction") or {}
    return {"method": method, "images": m["n_images"], "masks/image": m["masks_per_image"],
            "area median": area.get("median"), "area p90": area.get("p90"),
            "area > 1/3": m.get("area_fraction_over_third"), "precision (static)": m.get("precision"),
            "recall (static)": m.get("recall"), "on dynamic": m.get("dynamic_fraction")}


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
    rows, train_rows, det_lines, mask_galleries = [], [], [], []
    for a in artifacts:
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
            frame = frame.drop(columns=["precision (static)", "recall (static)", "on dynamic"])
        lines += ["## Generated masks", "",
                  "Masks per training image, mask area as a fraction of the image"
                  + (", and quality against the world's ground-truth labels (precision: share of mask area on static "
                     "structures; recall: share of the upper half's static area covered; on dynamic: share of mask "
                     "area on cars and people)." if has_quality else "."), "",
                  to_markdown(frame), ""]
        lines += mask_galleries
    if train_rows:
        lines += ["## Detector training (validation mAP, COCO-style)", "",
                  to_markdown(pd.DataFrame(train_rows).set_index("method")), ""]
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
