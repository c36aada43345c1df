"""Latency: when a measurement's correction takes effect, and when the next measurement may start.

A sensor that needs L seconds to turn the image taken at time t into a shift can only correct the robot from
t + L on, and (one computer, one measurement at a time) cannot start the next measurement before t + L; the
camera caps the rate as well. A slow method therefore corrects late and rarely, as a slow robot computer would.
"""

from __future__ import annotations

import heapq
import itertools
from typing import Any


class DelayQueue:
    """Items that become available at their ready time, handed out once, in ready order (ties: push order)."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, Any]] = []
        self._order = itertools.count()

    def push(self, ready_t: float, item: Any) -> None:
        heapq.heappush(self._heap, (float(ready_t), next(self._order), item))

    def pop_ready(self, t: float) -> list[Any]:
        """Every item whose ready time is at or before ``t`` that has not been handed out yet."""
        out = []
        while self._heap and self._heap[0][0] <= t + 1e-12:
            out.append(heapq.heappop(self._heap)[2])
        return out

    def __len__(self) -> int:
        return len(self._heap)


def next_start(start_t: float, latency_s: float, camera_hz: float) -> float:
    """When the measurement after one started at ``start_t`` may start: when this one ends, but not sooner than
    the next camera frame."""
    if camera_hz <= 0:
        raise ValueError(f"camera_hz must be positive, got {camera_hz}")
    return start_t + max(latency_s, 1.0 / camera_hz)
