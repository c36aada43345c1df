"""Rectifying a whole dataset: its parameters (checked), the split into folds, the working size, the tables with the
ground truth at the evaluation width, and every image undistorted and resized (one image: ``landmarks.data.rectify``).

The rectify stage plans (:func:`plan_rectify`: everything that can fail on bad data, before any output is touched),
then ``landmarks.artifacts.rectified.write_rectified`` runs :func:`rectify_images` into the artifact's folder.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from tqdm import tqdm

from landmarks.data.conditions import image_conditions, pair_conditions
from landmarks.data.imageio import SampleFormatWarning, encode_png
from landmarks.data.records import DataError, Dataset
from landmarks.data.rectify import Calibration, eval_scale, pyramid_size, rectify_image, working_size
from landmarks.data.split import Fold, check_folds

PAIR_COLUMNS = ["pair_id", "map_id", "query_id", "gt_px"]


@dataclass(frozen=True)
class RectifyParams:
    """``rectify.width`` / ``height`` (None: keep the aspect ratio) / ``pyramid_levels`` (working -> evaluation)."""

    width: int
    height: int | None
    pyramid_levels: int


def _integer(value, key: str, allow_none: bool = False, minimum: int = 1) -> int | None:
    """A config value that must be an integer >= ``minimum``; one line naming the key otherwise."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise DataError(f"{key}={value!r}: expected an integer >= {minimum}")
    try:
        number = float(value)
    except ValueError:
        raise DataError(f"{key}={value!r}: expected an integer >= {minimum}") from None
    if not np.isfinite(number) or number != int(number) or number < minimum:
        raise DataError(f"{key}={value!r}: expected an integer >= {minimum}")
    return int(number)


def rectify_params(rectify: Mapping) -> RectifyParams:
    """The ``rectify`` config block (a plain mapping), checked where it is read."""
    return RectifyParams(_integer(rectify.get("width"), "rectify.width"),
                         _integer(rectify.get("height"), "rectify.height", allow_none=True),
                         _integer(rectify.get("pyramid_levels"), "rectify.pyramid_levels", minimum=0))


def calibration_from(raw) -> Calibration | None:
    """``dataset.calibration`` (a plain mapping or None): a finite 3x3 camera matrix (positive focal lengths) and 4,
    5, 8, 12 or 14 distortion coefficients; one line naming the key otherwise."""
    if not raw:
        return None
    if not isinstance(raw, dict) or set(raw) != {"camera_matrix", "distortion"}:
        raise DataError(f"dataset.calibration: expected {{camera_matrix: 3x3, distortion: [k1, k2, p1, p2, k3]}}, got {raw!r}")
    try:
        k = np.asarray(raw["camera_matrix"], dtype=np.float64)
    except (ValueError, TypeError):
        raise DataError(f"dataset.calibration.camera_matrix: not a 3x3 matrix of numbers: {raw['camera_matrix']!r}") from None
    if k.shape != (3, 3) or not np.isfinite(k).all() or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise DataError(f"dataset.calibration.camera_matrix: expected a finite 3x3 matrix with positive fx, fy, "
                        f"got {raw['camera_matrix']!r}")
    try:
        d = np.asarray(raw["distortion"], dtype=np.float64).ravel()
    except (ValueError, TypeError):
        raise DataError(f"dataset.calibration.distortion: not a list of numbers: {raw['distortion']!r}") from None
    if d.size not in (4, 5, 8, 12, 14) or not np.isfinite(d).all():
        raise DataError(f"dataset.calibration.distortion: expected 4, 5, 8, 12 or 14 finite coefficients, "
                        f"got {raw['distortion']!r}")
    return Calibration(tuple(map(tuple, k.tolist())), tuple(d.tolist()))


def check_evaluated(dataset: Dataset, folds: list[Fold]) -> None:
    """Ground truth given but no pair evaluated (e.g. a split whose evaluation traversals have no pair): an error,
    not a "mean error nan". A recording without ground truth is aligned, not scored: no check."""
    n_eval = sum(len(f.eval_pair_ids) for f in folds)
    if not (dataset.pairs and dataset.has_ground_truth and n_eval == 0):
        return
    source = dataset.meta.get("source", dataset.name)
    trained = {dataset.record(i).traversal for f in folds for i in f.train_ids}
    held_out = [t for t in dataset.traversals if t not in trained]
    if held_out and not any(dataset.record(p.query_id).traversal in held_out for p in dataset.pairs):
        names = dataset.meta.get("traversals")
        raise DataError(f"{source}: {len(dataset.pairs)} pairs with ground truth, but the held-out traversals "
                        f"({', '.join(str(names[t] if names else t) for t in held_out)}) have no rows in "
                        f"{dataset.meta.get('ground_truth_file', 'the ground truth')}; add them or lower "
                        "dataset.split.n_eval_traversals")
    raise DataError(f"{source}: {len(dataset.pairs)} pairs with ground truth, but the split evaluates none of them "
                    "(check dataset.split and the map traversal)")


@dataclass(frozen=True)
class RectifyPlan:
    """What rectifying ``dataset`` gives besides the images: sizes, the folds and the two tables as written."""

    dataset: Dataset
    params: RectifyParams
    calibration: Calibration | None
    folds: list[Fold]
    size: tuple[int, int]  # working (width, height)
    scale: float  # source pixels -> evaluation pixels
    records: pd.DataFrame  # records.csv (with ``condition`` where the images have one)
    pairs: pd.DataFrame  # pairs.csv: gt_px at the evaluation width, gt_source_px, the pairs' conditions

    @property
    def eval_width(self) -> int:
        return pyramid_size(*self.size, self.params.pyramid_levels)[0]


def check_shifts_fit(dataset: Dataset) -> None:
    """A ground-truth shift as large as the image is no shift of one view against another: one line naming the
    dataset's source, the pair's images and the widths (every loader's ground truth is in source-image pixels)."""
    for pair in dataset.pairs:
        if not math.isnan(pair.gt_px) and abs(pair.gt_px) >= dataset.width:  # NaN: not given, not scored
            raise DataError(f"{dataset.meta.get('source', dataset.name)}: the ground-truth shift of {pair.query_id} "
                            f"against the map image {pair.map_id} is {pair.gt_px:g} px, not less than the image "
                            f"width ({dataset.width} px; shifts are in source-image pixels)")


def plan_rectify(dataset: Dataset, split: Callable[[Dataset], list[Fold]], params: RectifyParams,
                 calibration: Calibration | None = None, condition_rule=None) -> RectifyPlan:
    """Split ``dataset`` (checked: no leak, something evaluated) and build its tables. ``condition_rule`` labels
    images the loader left unlabelled (see ``landmarks.data.conditions``)."""
    check_shifts_fit(dataset)
    folds = split(dataset)
    check_folds(dataset, folds)
    check_evaluated(dataset, folds)
    size = working_size(dataset.width, dataset.height, params.width, params.height)
    scale = eval_scale(dataset.width, size[0], params.pyramid_levels)
    conditions = image_conditions(dataset, condition_rule)
    records = pd.DataFrame([{k: v for k, v in r.__dict__.items() if k != "condition"} for r in dataset.records])
    pairs = pd.DataFrame([p.__dict__ for p in dataset.pairs], columns=PAIR_COLUMNS)
    pairs["gt_source_px"] = pairs["gt_px"]
    pairs["gt_px"] = pairs["gt_source_px"] * scale
    if conditions is not None:  # per image, and per pair "<map>-<query>" (score and report break down by it)
        records["condition"] = [conditions[r.image_id] for r in dataset.records]
        m, q, label, cross = pair_conditions(dataset.pairs, conditions)
        pairs["map_condition"], pairs["query_condition"], pairs["condition"], pairs["cross"] = m, q, label, cross
    return RectifyPlan(dataset, params, calibration, folds, size, scale, records, pairs)


def rectify_labels(labels: np.ndarray, size) -> np.ndarray:
    """Labels are resized by nearest neighbour: an object id is never blended into another."""
    if (labels.shape[1], labels.shape[0]) == tuple(size):
        return labels
    return cv2.resize(labels.astype(np.uint16), size, interpolation=cv2.INTER_NEAREST)


# write(image_id, image png, labels png or None): stores one rectified image (in a worker process).
ImageWriter = Callable[[str, bytes, "bytes | None"], None]


def file_digest(data: bytes) -> str:
    """sha256 of one rectified file's bytes, as ``Rectified`` checks them."""
    return hashlib.sha256(data).hexdigest()


def _rectify_chunk(plan: RectifyPlan, ids: list[str], write: ImageWriter) -> tuple[dict[str, str], dict, list[str]]:
    dataset = plan.dataset
    digests, files, notes = {}, {}, []
    for image_id in ids:
        with warnings.catch_warnings(record=True) as caught:  # a worker's warnings do not reach the parent
            warnings.simplefilter("always", SampleFormatWarning)
            source = dataset.read_image(image_id)
        notes += [str(w.message) for w in caught if issubclass(w.category, SampleFormatWarning)]
        image = encode_png(rectify_image(source, plan.size, plan.calibration))
        h = hashlib.sha256(image)
        files[image_id] = {"image": h.hexdigest(), "labels": None}  # the image's own digest (file_digest)
        labels = None
        if dataset.read_labels is not None:
            labels = encode_png(rectify_labels(dataset.read_labels(image_id), plan.size).astype(np.uint16))
            files[image_id]["labels"] = file_digest(labels)
            h.update(labels)
        write(image_id, image, labels)
        digests[image_id] = h.hexdigest()
    return digests, files, notes


def sample_format_warnings(notes: list[str]) -> list[str]:
    """The per-file ``SampleFormatWarning`` messages (``<file>: <rule>``) as one line per rule, naming the files
    (the first five, and how many in all)."""
    files: dict[str, list[str]] = {}
    for note in notes:
        path, _, rule = note.partition(": ")
        files.setdefault(rule, []).append(path)
    out = []
    for rule, paths in files.items():
        named = ", ".join(paths[:5]) + (f", ... ({len(paths)} in all)" if len(paths) > 5 else "")
        out.append(f"{len(paths)} image(s) with {rule}: {named}")
    return out


def rectify_images(plan: RectifyPlan, write: ImageWriter, n_jobs: int = 1) -> tuple[dict[str, str], dict, list[str]]:
    """Rectify every image of the plan's dataset and hand its PNG (and its labels') to ``write``. Returns the sha256
    of each image's PNGs together, for the artifact's identity; each file's own (image id -> ``{"image": sha256,
    "labels": sha256 or None}``, :func:`file_digest`), which the reader checks before use; and the warnings reading
    them gave (``sample_format_warnings``). ``write`` must pickle (it runs in joblib's workers)."""
    # Chunks by place keep a synthetic place's scenery cached in one worker.
    by_place: dict[int, list[str]] = {}
    for r in plan.dataset.records:
        by_place.setdefault(r.place, []).append(r.image_id)
    jobs = (delayed(_rectify_chunk)(plan, ids, write) for ids in by_place.values())
    digests: dict[str, str] = {}
    files: dict[str, dict] = {}
    notes: list[str] = []
    with tqdm(total=len(plan.dataset.records), desc=f"rectify {plan.dataset.name}", unit="img") as bar:
        for done, done_files, chunk_notes in Parallel(n_jobs=n_jobs, return_as="generator")(jobs):
            digests.update(done)
            files.update(done_files)
            notes += chunk_notes
            bar.update(len(done))
    return digests, files, sample_format_warnings(notes)
