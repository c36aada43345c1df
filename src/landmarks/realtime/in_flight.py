"""Several camera frames in flight: throughput from cores that one frame cannot keep busy.

On 2 cores a detector on 2 threads is far from twice as fast as on 1 (RoI alignment, NMS and the Python between
operators run on one core), and so is OpenCV's SIFT on a 320 x 120 image (docs/sift_speed.md). Giving each core
its own frame, on one thread, raises the frames aligned per second; each frame then waits longer for its answer
(its latency is the single-threaded one). PyTorch, ONNX Runtime, OpenCV and BLAS release the GIL inside their
calls, so Python threads suffice.

- :func:`align_in_flight`: detector-based aligners on a :class:`RouteMap`, one detector per frame in flight.
- :func:`repeat_in_flight`: any aligner's per-frame side (``landmarks.align.base.repeat``) against its teach-time
  map (SIFT's stored keypoints and descriptors), under :func:`one_thread_per_frame`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TypeVar

import cv2
import numpy as np
import torch

from landmarks.align.base import Aligner, Alignment, repeat
from landmarks.align.matching import blas_libraries
from landmarks.navigation.borrowing import map_borrowing
from landmarks.navigation.route_map import Detector, FrameTiming, RouteMap

Frame = TypeVar("Frame")


@dataclass(frozen=True)
class InFlightRun:
    """Frames aligned with several in flight: results in input order, and the wall-clock seconds of the run."""

    results: list[tuple[Alignment, FrameTiming]]
    wall_s: float

    @property
    def frames_per_s(self) -> float:
        return len(self.results) / self.wall_s if self.wall_s > 0 else float("inf")

    @property
    def latency_s(self) -> float:
        """Mean seconds from a frame's start to its alignment (network + matching)."""
        return float(np.mean([timing.total_s for _, timing in self.results])) if self.results else 0.0


def align_in_flight(teach: RouteMap, frames: Sequence[tuple[str, np.ndarray]], detectors: Sequence[Detector],
                    aligner: Aligner) -> InFlightRun:
    """Align each (map key, camera frame) of ``frames`` with ``teach``, with ``len(detectors)`` frames in flight.

    Each frame borrows a detector no other frame is using, so detectors need not be thread-safe (give each its
    own model copy, e.g. one ``FastDetector`` per worker, with threads=1). The aligner is shared: aligners hold no
    per-call state.
    """
    if not detectors:
        raise ValueError("align_in_flight: at least one detector is needed")
    start = time.perf_counter()
    results = map_borrowing(lambda frame, detector: teach.align(frame[0], frame[1], detector, aligner), frames,
                            detectors)
    return InFlightRun(results, time.perf_counter() - start)


def _run(one: Callable[[Frame], tuple[Alignment, FrameTiming]], frames: Sequence[Frame], workers: int) -> InFlightRun:
    """``one`` on every frame, ``workers`` at a time; results in input order."""
    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(one, frames))
    return InFlightRun(results, time.perf_counter() - start)


@contextmanager
def one_thread_per_frame() -> Iterator[None]:
    """PyTorch, OpenCV and BLAS on one thread each inside the block, restored after: the cores go to the frames in
    flight.

    The settings are the process's, so this belongs around a whole run, not inside one frame's work (a frame's
    own BLAS limit, ``match_in_band``'s, then restores 1, not the count from before the run)."""
    opencv_threads, torch_threads = cv2.getNumThreads(), torch.get_num_threads()
    cv2.setNumThreads(1)
    torch.set_num_threads(1)
    try:
        with blas_libraries().limit(limits=1, user_api="blas"):
            yield
    finally:
        cv2.setNumThreads(opencv_threads)
        torch.set_num_threads(torch_threads)


def repeat_in_flight(aligner: Aligner, taught: Mapping[Hashable, object], frames: Sequence[tuple[Hashable, np.ndarray]],
                     workers: int = 2) -> InFlightRun:
    """Align each (map key, camera frame) of ``frames`` with its map image's teach-time side ``taught[key]``
    (``landmarks.align.base.teach``), ``workers`` frames in flight, each on one thread (:func:`one_thread_per_frame`).

    Gives the results of ``repeat(aligner, taught[key], frame, None)`` in turn, in input order: aligners hold no
    per-call state. For aligners that use no detections (the SIFT baseline); detector-based ones run
    through :func:`align_in_flight`. Each frame's ``FrameTiming`` is all matching (``detect_s`` 0).
    """
    if workers < 1:
        raise ValueError(f"repeat_in_flight: workers must be >= 1, got {workers}")
    if getattr(aligner, "uses_detections", False):
        raise ValueError("repeat_in_flight: this aligner needs detections; use align_in_flight")

    def one(frame: tuple[Hashable, np.ndarray]) -> tuple[Alignment, FrameTiming]:
        start = time.perf_counter()
        result = repeat(aligner, taught[frame[0]], frame[1], None)
        return result, FrameTiming(0.0, time.perf_counter() - start)

    with one_thread_per_frame():
        return _run(one, frames, workers)
