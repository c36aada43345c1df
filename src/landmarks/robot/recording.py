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
                  ground_truth: dict[int, float] | None = None) -> list[RecordedFrame]:
    """The frames of one traversal folder (see the module docstring); ``ground_truth``: place index -> shift in
    source pixels."""
    if not folder.is_dir():
        raise DataError(f"{folder}: no such traversal folder")
    images = sorted(((n, p) for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES
                     and (n := _place_number(p)) is not None), key=lambda np_: np_[0])
    if not images:
        raise DataError(f"{folder}: holds no images named by their place number")
    if not camera_hz > 0:
        raise ValueError(f"camera_hz must be > 0, got {camera_hz}")
    frames = []
    for k, (_, path) in enumerate(images):
        gt = math.nan
        if ground_truth is not None and k in ground_truth:
            gt = ground_truth[k] * _source_scale(path, prepare)
        frames.append(RecordedFrame(k / camera_hz, k * spacing_m, lambda p=path: prepare(read_rgb(p)), gt))
    return frames


def _source_scale(path: Path, prepare: Preparation) -> float:
    """Evaluation pixels per source pixel of the image at ``path``."""
    width = read_rgb(path).shape[1]
    return prepare.working_size[0] / width * prepare.eval_scale
