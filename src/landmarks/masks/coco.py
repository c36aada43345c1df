"""Generated masks as a COCO instance-segmentation document (RLE masks), the format the detector trains on.

One category, ``landmark`` (id 1). Every training image is listed, also those without masks (negatives), so a
reader can tell "no landmark found" from "image not processed".
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
from pycocotools import mask as mask_utils

from landmarks.data.records import DataError
from landmarks.types.rle import decode, encode

CATEGORY = {"id": 1, "name": "landmark", "supercategory": "landmark"}


def to_coco(masks: Mapping[str, np.ndarray], file_names: Mapping[str, str], info: dict | None = None) -> dict:
    """COCO dict of ``masks`` (image id -> (N, H, W) bool), in sorted image-id order; ids are 1-based ints."""
    images, annotations = [], []
    for index, image_id in enumerate(sorted(masks), start=1):
        m = np.asarray(masks[image_id], dtype=bool)
        h, w = m.shape[1:]
        images.append({"id": index, "file_name": file_names[image_id], "image_key": image_id, "height": int(h), "width": int(w)})
        for rle, inst in zip(encode(m), m):
            coco_rle = {"size": rle["size"], "counts": rle["counts"].encode("ascii")}
            x, y, bw, bh = mask_utils.toBbox(coco_rle).tolist()
            annotations.append({
                "id": len(annotations) + 1, "image_id": index, "category_id": CATEGORY["id"], "segmentation": rle,
                "area": int(inst.sum()), "bbox": [x, y, bw, bh], "iscrowd": 0,
            })
    return {"info": info or {}, "images": images, "annotations": annotations, "categories": [CATEGORY]}


def from_coco(doc: dict, source: str = "masks") -> dict[str, np.ndarray]:
    """Inverse of :func:`to_coco`: image key -> (N, H, W) bool. Raises DataError naming ``source`` on a bad file."""
    try:
        images = {im["id"]: im for im in doc["images"]}
        by_image: dict[int, list[dict]] = {i: [] for i in images}
        for ann in doc["annotations"]:
            by_image[ann["image_id"]].append(ann["segmentation"])
        out = {}
        for i, im in images.items():
            rles = by_image[i]
            shape = (int(im["height"]), int(im["width"]))
            masks = decode(rles, shape)
            out[im.get("image_key", im["file_name"])] = masks
        return out
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(f"{source}: not a valid COCO mask file ({type(exc).__name__}: {exc})") from None
