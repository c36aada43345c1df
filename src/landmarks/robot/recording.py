"""A repeat's frames as the robot saw them: in time order, each with its odometry distance along the path, decoded
and rectified only when aligned (``RecordedFrame.image``), exactly as rectify prepared the map's images: undistorted
with the recording's calibration, resized to the map's working size, then ``pyramid_levels`` down.

A ROS bag (ROS 1 ``.bag`` file or ROS 2 folder; a split recording's parts): every image of the image topic whose
stamp the odometry covers, its distance from the odometry (``landmarks.data.rosbag.recorded_frames``). An image
folder (``<traversal>/<place>.png``, the folders format): one frame per image in place order, the k-th place k
spacings along, stamped ``1 / camera_hz`` apart from 0 (a folder holds no frame times).

Ground truth (``ground_truth.csv`` beside the recording, the folders format: ``traversal,place,shift_px`` relative
to the map traversal, in source pixels) is given to the frame picked for each place (the one nearest it), scaled to
the evaluation width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from landmarks.data.imageio import read_rgb
from landmarks.data.records import DataError
from landmarks.data.rectify import Calibration, pyramid_down, rectify_image
from landmarks.navigation.replay import RecordedFrame

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")


@dataclass(frozen=True)
class Preparation:
    """How a source frame becomes a map-ready image: the map's working size (width, height), pyramid levels and the
    calibration (None: none)."""

    working_size: tuple[int, int]
    pyramid_levels: int
    calibration: Calibration | None = None

    def __call__(self, source: np.ndarray) -> np.ndarray:
        return pyramid_down(rectify_image(source, self.working_size, self.calibration), self.pyramid_levels)

    @property
    def eval_scale(self) -> float:
        """Evaluation pixels per working pixel."""
        return 0.5 ** self.pyramid_levels


def _place_number(path: Path) -> float | None:
    try:
        value = float(path.stem)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def folder_frames(folder: Path, prepare: Preparation, spacing_m: float, camera_hz: float,
                  ground_truth: Path | None = None, map_traversal: str | None = None) -> list[RecordedFrame]:
    """The frames of one traversal folder (see the module docstring), its images' place numbers the keys of
    ``ground_truth`` (a ``ground_truth.csv``; the traversal is the folder's name)."""
    if not folder.is_dir():
        raise DataError(f"{folder}: no such traversal folder")
    images = sorted(((n, p) for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES
                     and (n := _place_number(p)) is not None), key=lambda np_: np_[0])
    if not images:
        raise DataError(f"{folder}: holds no images named by their place number")
    if not camera_hz > 0:
        raise ValueError(f"camera_hz must be > 0, got {camera_hz}")
    shifts = {} if ground_truth is None else place_shifts(ground_truth, folder.name, [n for n, _ in images],
                                                          map_traversal)
    frames = []
    for k, (_, path) in enumerate(images):
        gt = math.nan
        if k in shifts:
            gt = shifts[k] * _source_scale(path, prepare)
        frames.append(RecordedFrame(k / camera_hz, k * spacing_m, lambda p=path: prepare(read_rgb(p)), gt))
    return frames


def _source_scale(path: Path, prepare: Preparation) -> float:
    """Evaluation pixels per source pixel of the image at ``path``."""
    width = read_rgb(path).shape[1]
    return prepare.working_size[0] / width * prepare.eval_scale


class _ThisRepeat(dict):
    """The ``ids`` of ``read_shifts`` for one repeat: its own and the map traversal's places strictly (a row of
    another place is an error), every other traversal's rows accepted and left out (one file serves many repeats)."""

    def __init__(self, known: dict, traversals: set[str]):
        super().__init__(known)
        self.traversals = traversals

    def __contains__(self, key) -> bool:
        return key[0] not in self.traversals or dict.__contains__(self, key)


def place_shifts(gt_path: Path, traversal: str, places: list[float], map_traversal: str | None) -> dict[int, float]:
    """{place index: shift(repeat) - shift(map)} in source pixels from a ``ground_truth.csv`` (the folders format;
    places keyed by their number, metres along the path for a bag), its map's own rows 0 where absent."""
    from landmarks.data.ground_truth import read_shifts

    key_of = {round(p, 6): i for i, p in enumerate(places)}
    names = {traversal} | ({map_traversal} if map_traversal else set())
    known = {(t, k): k for t in names for k in key_of}
    shifts = read_shifts(gt_path, lambda text: round(float(text), 6), _ThisRepeat(known, names))
    out = {}
    for k, i in key_of.items():
        if (traversal, k) in shifts:
            out[i] = shifts[(traversal, k)] - shifts.get((map_traversal, k), 0.0)
    return out


def bag_frames(parts: list[Path], prepare: Preparation, *, image_topic: str, odometry_topic: str,
               camera_info_topic: str | None = None, min_step_m: float = 0.01, spacing_m: float = 1.0,
               ground_truth: Path | None = None, map_traversal: str | None = None) -> tuple[list[RecordedFrame], str]:
    """The frames of one recorded traversal (a bag, a ROS 2 folder, or a split recording's parts in order) and its
    name; with ``ground_truth``, the frame nearest each place (``spacing_m`` apart) carries its shift."""
    from landmarks.data.rosbag import BagImageReader, recorded_images

    rec = recorded_images(list(parts), image_topic, odometry_topic, camera_info_topic, progress=False,
                          min_step_m=min_step_m)
    refs = {str(i): ref for i, ref in enumerate(rec.refs)}
    read = BagImageReader(refs, {p: rec.calibration for p in rec.parts})
    gt = {}
    if ground_truth is not None:
        n_places = int(math.floor(rec.distances_m[-1] / spacing_m + 1e-9)) + 1
        shifts = place_shifts(ground_truth, rec.name, [k * spacing_m for k in range(n_places)], map_traversal)
        source_width = read("0").shape[1]
        scale = prepare.working_size[0] / source_width * prepare.eval_scale
        for k, shift in shifts.items():
            gt[int(np.abs(rec.distances_m - k * spacing_m).argmin())] = shift * scale
    frames = [RecordedFrame(float(t), float(d), lambda i=i: prepare(read(str(i))), gt.get(i, math.nan))
              for i, (t, d) in enumerate(zip(rec.stamps, rec.distances_m))]
    return frames, rec.name
