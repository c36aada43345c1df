"""The interface every mask-generation method implements, and helpers shared by the methods.

A method splits the training records into independent jobs (``plan``) and turns one job's images into instance
masks (``run``), so one stage can run any method in parallel over jobs::

    jobs = method.plan(train_records)
    run = joblib.delayed(method.run)
    results = joblib.Parallel(n_jobs)(run(job, images_of(job), records_by_id) for job in jobs)
    masks, table = refine.combine_results(results)  # image_id -> (N, H, W) bool

Images that no job targets (``unplanned``) get no masks: the methods skip what they cannot process (a place seen
in a single traversal, a traversal of a single image) instead of failing.

Size conventions: parameters given in pixels are defined, as in the study, for images 640 pixels wide (640 x 320).
Lengths scale with the image width (``scale_length``), areas with the image area (``scale_area``).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Iterable, Mapping, Protocol, Sequence

import numpy as np
import pandas as pd

from landmarks.data.records import DataError, ImageRecord

#: The image size the study's pixel parameters refer to (width, height).
REFERENCE_SIZE = (640, 320)


@dataclass(frozen=True)
class MaskJob:
    """One independent unit of work.

    targets: image ids that receive masks from this job.
    context: extra image ids the job reads (partners, the next frame); they receive no masks from it.
    """

    targets: tuple[str, ...]
    context: tuple[str, ...] = ()

    @property
    def image_ids(self) -> tuple[str, ...]:
        """Every image the job reads: targets first, then context."""
        return self.targets + self.context


@dataclass
class MaskResult:
    """What one job produces.

    masks: image_id -> (N, H, W) bool instance masks, one entry per target (N may be 0).
    table: optional per-job table (Temporal: the FreMEn parameters of a place's features).
    """

    masks: dict[str, np.ndarray]
    table: pd.DataFrame | None = None


class MaskMethod(Protocol):
    def plan(self, records: Sequence[ImageRecord]) -> list[MaskJob]:
        """Split the training records into jobs; deterministic."""
        ...

    def run(
        self, job: MaskJob, images: Mapping[str, np.ndarray], records: Mapping[str, ImageRecord]
    ) -> MaskResult:
        """Masks for the job's targets. ``images`` holds at least ``job.image_ids`` (H x W x 3 uint8 RGB)."""
        ...


def scale_length(px: float, width: int) -> float:
    """A length of ``px`` pixels at 640 pixels wide, expressed at ``width`` pixels wide."""
    return px * width / REFERENCE_SIZE[0]


def scale_area(px: float, height: int, width: int) -> float:
    """An area of ``px`` pixels at 640 x 320, expressed for an image of ``height`` x ``width`` (same fraction)."""
    return px * (height * width) / (REFERENCE_SIZE[0] * REFERENCE_SIZE[1])


def empty_masks(height: int, width: int) -> np.ndarray:
    """No instances: a (0, H, W) bool array."""
    return np.zeros((0, height, width), bool)


def job_images(job: MaskJob, images: Mapping[str, np.ndarray]) -> tuple[list[np.ndarray], int, int]:
    """The job's images in ``job.image_ids`` order, checked to be H x W x 3 uint8 of one size.

    Returns
    -------
    imgs : list of ndarray
    height, width : int

    Raises
    ------
    DataError
        If an image is missing, not H x W x 3, or the sizes differ (the message names the image ids).
    """
    imgs = []
    for image_id in job.image_ids:
        if image_id not in images:
            raise DataError(f"mask job: image {image_id!r} was not provided")
        img = np.asarray(images[image_id])
        if img.ndim != 3 or img.shape[2] != 3:
            raise DataError(f"mask job: image {image_id!r} has shape {img.shape}, expected H x W x 3")
        imgs.append(np.ascontiguousarray(img, dtype=np.uint8))
    sizes = {img.shape[:2] for img in imgs}
    if len(sizes) > 1:
        desc = ", ".join(f"{i!r} {h}x{w}" for i, (h, w) in zip(job.image_ids, (im.shape[:2] for im in imgs)))
        raise DataError(f"mask job: images differ in size (H x W): {desc}")
    height, width = imgs[0].shape[:2]
    return imgs, height, width


def by_place(records: Iterable[ImageRecord]) -> dict[int, list[ImageRecord]]:
    """Records grouped by place, places in ascending order, each group sorted by (traversal, time, id)."""
    groups: dict[int, list[ImageRecord]] = defaultdict(list)
    for r in records:
        groups[r.place].append(r)
    return {p: sorted(g, key=lambda r: (r.traversal, r.time, r.image_id)) for p, g in sorted(groups.items())}


def by_traversal(records: Iterable[ImageRecord]) -> dict[int, list[ImageRecord]]:
    """Records grouped by traversal, traversals in ascending order, each group sorted by (place, time, id)."""
    groups: dict[int, list[ImageRecord]] = defaultdict(list)
    for r in records:
        groups[r.traversal].append(r)
    return {t: sorted(g, key=lambda r: (r.place, r.time, r.image_id)) for t, g in sorted(groups.items())}


def unplanned(records: Sequence[ImageRecord], jobs: Sequence[MaskJob]) -> list[str]:
    """Ids of the records no job targets (the items a method skipped), in record order."""
    targeted = {i for job in jobs for i in job.targets}
    return [r.image_id for r in records if r.image_id not in targeted]


def restrict_targets(jobs: Sequence[MaskJob], targets: set[str]) -> list[MaskJob]:
    """Jobs that produce masks only for ``targets``: other targets become context (still read, e.g. by Temporal's
    visibility series), and jobs left without a target are dropped."""
    out = []
    for job in jobs:
        kept = tuple(t for t in job.targets if t in targets)
        if kept:
            moved = tuple(t for t in job.targets if t not in targets)
            out.append(MaskJob(kept, moved + tuple(c for c in job.context if c not in moved)))
    return out
