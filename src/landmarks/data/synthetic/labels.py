"""The label encoding of rendered label images (int32, same size as the image).

    0           sky
    1           ground
    2           the distant skyline (a static structure at infinity)
    3 .. 999    static structure instances: each building, lamp post, sign pole, tree has its own id
                (windows belong to their building, a lamp head to its post, a crown to its trunk)
    >= 1000     dynamic objects: 1000 + object id (parked cars, then people; ids are stable per slot)
    >= 100000   periodic objects, also dynamic: 100000 + k (staff cars and service vans by parking slot, then
                wheelie bins; see ``dynamic``). They come and go on the clock (a 6 h van round, a 24 h work shift,
                bins out overnight) and count as dynamic, not as landmarks: each is absent most of the day.
"""

from __future__ import annotations

import numpy as np

SKY, GROUND, SKYLINE = 0, 1, 2
DYNAMIC = 1000
PERIODIC = 100000


def is_static(labels: np.ndarray) -> np.ndarray:
    """True where a label is a static structure (skyline included; sky and ground excluded)."""
    labels = np.asarray(labels)
    return (labels >= SKYLINE) & (labels < DYNAMIC)


def is_dynamic(labels: np.ndarray) -> np.ndarray:
    """True where a label is a dynamic object (car, person, or a periodic object)."""
    return np.asarray(labels) >= DYNAMIC


def is_periodic(labels: np.ndarray) -> np.ndarray:
    """True where a label is a periodic object (staff car, service van, wheelie bin); these are dynamic too."""
    return np.asarray(labels) >= PERIODIC
