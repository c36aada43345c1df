"""Things that change between traversals: parked cars and walking people, as functions of (seed, time).

Each parking slot alternates between occupancy epochs of its own length (2.5-7 h) and phase; in each epoch a
hash of (seed, slot, epoch) decides whether a car is there and which (size, colour, exact spot). So two traversals
a couple of hours apart mostly see different cars, while a 1-minute traversal almost never sees one change.
People walk to and fro along a stretch of pavement during epochs of 15-45 minutes and move continuously, so
they are also in different places at consecutive places of one traversal. Fewer people are out at night.

Dynamic object ids are stable per slot: car slot i is object i, walker j is object n_parking + j; their label is
1000 + object id.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from landmarks.data.synthetic.labels import DYNAMIC
from landmarks.data.synthetic.layout import GroundGrid, arc_range
from landmarks.data.synthetic.route import Route
from landmarks.data.synthetic.shapes import CAR_BODY, CAR_GLASS, HEAD, PERSON, ShapeBuilder, Shapes, box_corners
from landmarks.data.synthetic.texture import hash_unit

DYNAMIC_LABEL = DYNAMIC
CAR_LATERAL_M = 2.35

_CAR_COLOURS = np.array([(0.80, 0.80, 0.80), (0.04, 0.04, 0.05), (0.52, 0.53, 0.56), (0.55, 0.05, 0.04),
                         (0.07, 0.14, 0.45), (0.08, 0.25, 0.14), (0.78, 0.60, 0.10), (0.62, 0.56, 0.45)])
_CLOTHES = np.array([(0.70, 0.10, 0.10), (0.10, 0.20, 0.60), (0.85, 0.85, 0.80), (0.10, 0.10, 0.10),
                     (0.20, 0.45, 0.20), (0.90, 0.60, 0.10), (0.45, 0.30, 0.50), (0.50, 0.50, 0.52)])
_TROUSERS = np.array([(0.08, 0.10, 0.22), (0.10, 0.10, 0.10), (0.35, 0.30, 0.22), (0.30, 0.30, 0.32)])
_SKIN = np.array([(0.85, 0.65, 0.52), (0.62, 0.44, 0.32), (0.38, 0.25, 0.17)])


@dataclass(frozen=True, eq=False)
class DynamicSlots:
    """Where dynamic objects may appear, and their time schedules.

    parking: (n, 3) slot centre x, y and heading; park_period_s / park_phase_s: (n,) occupancy epochs.
    walk_s0 / walk_len: (m,) arc-length start and length of each walker's stretch; walk_offset: (m,) signed
    lateral offset (+ left); walk_period_s / walk_phase_s / walk_speed: (m,) epochs and walking speed (m/s).
    """

    parking: np.ndarray
    park_period_s: np.ndarray
    park_phase_s: np.ndarray
    walk_s0: np.ndarray
    walk_len: np.ndarray
    walk_offset: np.ndarray
    walk_period_s: np.ndarray
    walk_phase_s: np.ndarray
    walk_speed: np.ndarray

    @property
    def n_objects(self) -> int:
        return len(self.parking) + len(self.walk_s0)


def layout_dynamic(route: Route, grid: GroundGrid, rng: np.random.Generator) -> DynamicSlots:
    """Parking slots every 5.5-7.5 m on both sides (reserved in ``grid``) and walkers' pavement stretches."""
    slots, walks = [], []
    for side in (1.0, -1.0):
        s, end = arc_range(route, 10.0)
        s += rng.uniform(0.0, 5.0)
        while s < end:
            centre = route.position(s) + side * CAR_LATERAL_M * route.left_normal(s)
            heading = float(route.heading(s))
            if grid.reserve(grid.polygon(box_corners(centre, heading, 4.9, 1.9)), clearance_m=1.3):
                slots.append((*centre, heading))
            s += rng.uniform(5.5, 7.5)
        s, end = arc_range(route, 10.0)
        for s0 in np.arange(s, end, 9.0):
            walks.append((s0 + rng.uniform(-3, 3), rng.uniform(10.0, 30.0), side * rng.uniform(4.4, 5.0)))
    n, m = len(slots), len(walks)
    park_period = rng.uniform(2.5, 7.0, n) * 3600.0
    walk_period = rng.uniform(15.0, 45.0, m) * 60.0
    walks_a = np.array(walks).reshape(-1, 3)
    return DynamicSlots(
        parking=np.array(slots).reshape(-1, 3), park_period_s=park_period,
        park_phase_s=rng.uniform(0, 1, n) * park_period,
        walk_s0=walks_a[:, 0], walk_len=walks_a[:, 1], walk_offset=walks_a[:, 2], walk_period_s=walk_period,
        walk_phase_s=rng.uniform(0, 1, m) * walk_period, walk_speed=rng.uniform(0.9, 1.5, m),
    )


def dynamic_shapes(seed: int, route: Route, slots: DynamicSlots, time: float, daylight: float) -> Shapes:
    """The cars and people present at ``time`` (UNIX seconds), as shapes with labels 1000 + object id."""
    b = ShapeBuilder()
    _cars(b, seed, slots, time)
    _people(b, seed, route, slots, time, daylight)
    return b.build()


def _cars(b: ShapeBuilder, seed: int, slots: DynamicSlots, time: float) -> None:
    epoch = np.floor((time + slots.park_phase_s) / slots.park_period_s).astype(np.int64)
    ids = np.arange(len(epoch))
    h = hash_unit(seed, ids[:, None], epoch[:, None], np.arange(10)[None, :])  # (n, 10) properties per car
    for i in np.flatnonzero(h[:, 0] < 0.6):
        hi = h[i]
        x, y, heading = slots.parking[i]
        heading += np.radians(6.0 * (hi[1] - 0.5)) + (np.pi if hi[2] < 0.5 else 0.0)  # parked either way round
        t = np.array([np.cos(heading), np.sin(heading)])
        centre = np.array([x, y]) + (hi[3] - 0.5) * 0.8 * t
        length, width = 3.8 + 1.0 * hi[4], 1.72 + 0.18 * hi[5]
        colour = _CAR_COLOURS[int(hi[6] * len(_CAR_COLOURS))] * (0.9 + 0.2 * hi[7])
        label, key = DYNAMIC_LABEL + int(i), int(i) * 7919 + int(epoch[i])
        roof = 1.38 + 0.15 * hi[8]
        b.box(centre, heading, length, width, 0.14, 0.92, label, CAR_BODY, colour, key=key)
        b.box(centre - 0.08 * length * t, heading, 0.5 * length, width - 0.14, 0.92, roof, label, CAR_GLASS,
              colour, (0.10, 0.12, 0.14), key=key)


def _people(b: ShapeBuilder, seed: int, route: Route, slots: DynamicSlots, time: float, daylight: float) -> None:
    epoch = np.floor((time + slots.walk_phase_s) / slots.walk_period_s).astype(np.int64)
    ids = np.arange(len(epoch))
    h = hash_unit(seed, ids[:, None], epoch[:, None], np.arange(100, 108)[None, :])  # (m, 8) per walker
    present = h[:, 0] < 0.15 + 0.45 * daylight
    # Walk to and fro: a triangle wave of the distance walked since the epoch began, from a random start.
    since = time + slots.walk_phase_s - epoch * slots.walk_period_s
    u = h[:, 1] * 2.0 + since * slots.walk_speed / slots.walk_len
    along = slots.walk_s0 + slots.walk_len * np.abs(np.mod(u, 2.0) - 1.0)
    pos = route.position(along) + slots.walk_offset[:, None] * route.left_normal(along)
    present[present] &= route.distance(pos[present]) > 3.8  # offset curves cut the inside of tight turns
    n_park = len(slots.parking)
    for j in np.flatnonzero(present):
        hj = h[j]
        label = DYNAMIC_LABEL + n_park + int(j)
        height, r = 1.55 + 0.35 * hj[2], 0.19 + 0.07 * hj[3]
        shirt = _CLOTHES[int(hj[4] * len(_CLOTHES))]
        trousers = _TROUSERS[int(hj[5] * len(_TROUSERS))]
        b.cylinder(pos[j], r, 0.0, height - 0.24, label, PERSON, shirt, trousers, params=(0.47 * height,),
                   key=int(j))
        b.ellipsoid((*pos[j], height - 0.12), 0.11, 0.13, label, HEAD, _SKIN[int(hj[6] * len(_SKIN))],
                    (0.08, 0.06, 0.05), key=int(j))
