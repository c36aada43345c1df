"""Several camera frames in flight: throughput from cores that one frame cannot keep busy.

On 2 cores a detector on 2 threads is far from twice as fast as on 1 (RoI alignment, NMS and the Python between
operators run on one core). Giving each core its own frame, with its own single-threaded detector, raises the
frames aligned per second; each frame then waits longer for its answer (its latency is the single-threaded one).
PyTorch and ONNX Runtime release the GIL inside their operators, so Python threads suffice.
"""

from __future__ import annotations

import queue
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from landmarks.align.base import Aligner, Alignment
from landmarks.navigation.teach_map import Detector, FrameTiming, TeachMap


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


def align_in_flight(teach: TeachMap, frames: Sequence[tuple[str, np.ndarray]], detectors: Sequence[Detector],
                    aligner: Aligner) -> InFlightRun:
    """Align each (map key, camera frame) of ``frames`` with ``teach``, with ``len(detectors)`` frames in flight.

    Each frame borrows a detector no other frame is using, so detectors need not be thread-safe (give each its
    own model copy, e.g. one ``FastDetector`` per worker, with threads=1). The aligner is shared: aligners hold no
    per-call state.
    """
    if not detectors:
        raise ValueError("align_in_flight: at least one detector is needed")
    free: queue.Queue = queue.Queue()
    for detector in detectors:
        free.put(detector)

    def one(frame: tuple[str, np.ndarray]) -> tuple[Alignment, FrameTiming]:
        detector = free.get()
        try:
            return teach.align(frame[0], frame[1], detector, aligner)
        finally:
            free.put(detector)

    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=len(detectors)) as pool:
        results = list(pool.map(one, frames))
    return InFlightRun(results, time.perf_counter() - start)
