"""Things that change between traversals: parked cars and walking people, as functions of (seed, time).

Each parking slot alternates between occupancy epochs of its own length (2.5-7 h) and phase; in each epoch a
hash of (seed, slot, epoch) decides whether a car is there and which (size, colour, exact spot). So two traversals
a couple of hours apart mostly see different cars, while a 1-minute traversal almost never sees one change.
People walk to and fro along a stretch of pavement during epochs of 15-45 minutes and move continuously, so
they are also in different places at consecutive places of one traversal. Fewer people are out at night.

Dynamic object ids are stable per slot: car slot i is object i, walker j is object n_parking + j; their label is
1000 + object id.

Periodic objects (``layout_periodic``): what a campus courtyard does on the clock, every day, in local solar time.
Some parking slots belong to staff: the same car stands there for the work shift (``SHIFT_HOURS``, 08:00-16:00,
arriving and leaving up to ``JITTER_H`` off each day) and the slot is empty otherwise; a loading bay takes the
service van on its round every ``VAN_ROUND_H`` hours (00, 06, 12, 18 h: at the bay from half an hour before the
round hour to ``VAN_STAY_H`` - 0.5 h after it); groups of wheelie bins stand at the kerb overnight (put out at
19:00, taken in at 07:00). The van's process has a 6 h period (inside the study's Temporal band, 3.5-12 h); the
shift cars' and the bins' are 24 h processes (outside it, as the day-night cycle). Periodic objects are labelled
**dynamic**, in their own range ``PERIODIC`` + k (``labels.is_periodic``): each is absent for most of the day
(the van 2 h in 6, a shift car 16 h in 24, the bins 12 h in 24), so a map taught at one hour cannot count on it;
the mask-quality figures report the share of a mask on them separately.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from landmarks.data.synthetic.labels import DYNAMIC, PERIODIC
from landmarks.data.synthetic.layout import GroundGrid, arc_range
from landmarks.data.synthetic.route import Route
from landmarks.data.synthetic.shapes import (CAR_BODY, CAR_GLASS, HEAD, PERSON, POLE, ShapeBuilder, Shapes,
                                             box_corners)
from landmarks.data.synthetic.texture import hash_unit

DYNAMIC_LABEL = DYNAMIC
CAR_LATERAL_M = 2.35

# Periodic objects (local solar hours; see the module docstring).
SHIFT_HOURS = (8.0, 16.0)  # staff cars: parked for the work shift
VAN_ROUND_H = 6.0  # the service van's round: at 00, 06, 12 and 18 h
VAN_STAY_H = 2.0  # at the bay from 0.5 h before the round hour
BIN_HOURS = (19.0, 7.0)  # wheelie bins out at the kerb overnight
JITTER_H = 0.4  # each day's (each round's) times vary by up to this much either way
STAFF_SHARE = 0.25  # share of the parking slots that are staff slots
BAY_EVERY_M = 60.0  # a loading bay per this much route (at most a fifth of the slots)
SLOT_CAR, SLOT_STAFF, SLOT_BAY = 0, 1, 2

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
    slot_kind: np.ndarray | None = None  # (n,) SLOT_CAR / SLOT_STAFF / SLOT_BAY; None: all ordinary
    bins: np.ndarray | None = None  # (k, 3) wheelie-bin centre x, y and heading (a bin group is 1-3 bins)

    @property
    def n_objects(self) -> int:
        return len(self.parking) + len(self.walk_s0)

    def kinds(self) -> np.ndarray:
        return np.zeros(len(self.parking), np.int8) if self.slot_kind is None else self.slot_kind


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


def layout_periodic(slots: DynamicSlots, route: Route, grid: GroundGrid, rng: np.random.Generator) -> DynamicSlots:
    """``slots`` with staff slots and loading bays among its parking slots and wheelie-bin spots at the kerb
    (reserved in ``grid``). ``rng`` is a stream of its own, so the rest of the world does not change with it."""
    n = len(slots.parking)
    kind = np.full(n, SLOT_CAR, np.int8)
    if n >= 3:  # at least one slot of each kind
        n_bays = max(1, min(int(round(2 * route.length / BAY_EVERY_M)), n // 5))
        n_staff = max(1, int(round(STAFF_SHARE * n)))
        order = rng.permutation(n)
        kind[order[:n_bays]] = SLOT_BAY
        kind[order[n_bays:n_bays + n_staff]] = SLOT_STAFF
    bins = []
    for side in (1.0, -1.0):
        s, end = arc_range(route, 10.0)
        s += rng.uniform(0.0, 8.0)
        while s < end:
            for k in range(int(rng.integers(1, 4))):  # a group of 1-3 bins side by side
                sk = s + 0.75 * k
                pos = route.position(sk) + side * rng.uniform(3.95, 4.15) * route.left_normal(sk)
                heading = float(route.heading(sk)) + (np.pi / 2 if side > 0 else -np.pi / 2)  # lid towards the road
                if not grid.reserve(grid.polygon(box_corners(pos, heading, 0.6, 0.7)), clearance_m=3.6):
                    break
                bins.append((*pos, heading))
            s += rng.uniform(12.0, 20.0)
    return replace(slots, slot_kind=kind, bins=np.array(bins, np.float64).reshape(-1, 3))


def dynamic_shapes(seed: int, route: Route, slots: DynamicSlots, time: float, daylight: float,
                   utc_offset_h: float = 0.0) -> Shapes:
    """The cars, people and periodic objects present at ``time`` (UNIX seconds), as shapes with labels
    1000 + object id (cars, people) and ``PERIODIC`` + k (staff cars, vans, bins; see ``periodic_present``)."""
    b = ShapeBuilder()
    _cars(b, seed, slots, time)
    _people(b, seed, route, slots, time, daylight)
    _periodic(b, seed, slots, time + utc_offset_h * 3600.0)
    return b.build()


def _on_daily(seed: int, obj: np.ndarray, local: float, start_h: float, end_h: float, key: int) -> np.ndarray:
    """(k,) bool: object ``obj`` is out between ``start_h`` and ``end_h`` (local hours, possibly across midnight)
    on the local day of ``local`` seconds, each day's times off by up to JITTER_H (a hash of seed, object, day)."""
    hour, day = (local / 3600.0) % 24.0, np.floor(local / 86400.0)
    on = np.zeros(len(obj), bool)
    for d, h in ((day, hour), (day - 1, hour + 24.0)):  # the interval may have begun the day before
        a = start_h + JITTER_H * (2 * hash_unit(seed, obj, int(d), key) - 1)
        e = end_h + (24.0 if end_h < start_h else 0.0) + JITTER_H * (2 * hash_unit(seed, obj, int(d), key + 1) - 1)
        on |= (h >= a) & (h < e)
    return on


def periodic_present(seed: int, slots: DynamicSlots, local: float) -> dict[str, np.ndarray]:
    """Which periodic objects are out at local solar time ``local`` (seconds): {"staff": slot indices with their
    car, "bay": slot indices with the van, "bins": bin indices}."""
    kind = slots.kinds()
    staff, bay = np.flatnonzero(kind == SLOT_STAFF), np.flatnonzero(kind == SLOT_BAY)
    out = {"staff": staff[_on_daily(seed, staff, local, *SHIFT_HOURS, 0x57AF)]}
    rnd = np.floor((local / 3600.0 + 0.5) / VAN_ROUND_H)  # the round whose stay may cover this time
    since_h = local / 3600.0 - (rnd * VAN_ROUND_H - 0.5)
    late = 0.25 * (2 * hash_unit(seed, bay, int(rnd), 0xBA7) - 1)  # each round a quarter hour early or late
    out["bay"] = bay[(since_h - late >= 0) & (since_h - late < VAN_STAY_H)]
    n_bins = 0 if slots.bins is None else len(slots.bins)
    bins = np.arange(n_bins)
    out["bins"] = bins[_on_daily(seed, bins, local, *BIN_HOURS, 0xB1)]
    return out


def _periodic(b: ShapeBuilder, seed: int, slots: DynamicSlots, local: float) -> None:
    """Staff cars (the same car every day), the service van and the wheelie bins that are out now."""
    present = periodic_present(seed, slots, local)
    n = len(slots.parking)
    for i in present["staff"]:
        hi = hash_unit(seed, int(i), 0x57AF, np.arange(10))  # the slot's own car, every day
        x, y, heading = slots.parking[i]
        heading += np.radians(4.0 * (hi[1] - 0.5)) + (np.pi if hi[2] < 0.5 else 0.0)
        t = np.array([np.cos(heading), np.sin(heading)])
        length, width = 3.9 + 0.9 * hi[4], 1.74 + 0.16 * hi[5]
        colour = _CAR_COLOURS[int(hi[6] * len(_CAR_COLOURS))] * (0.9 + 0.2 * hi[7])
        label, key = PERIODIC + int(i), 50000 + int(i)
        b.box(np.array([x, y]), heading, length, width, 0.14, 0.92, label, CAR_BODY, colour, key=key)
        b.box(np.array([x, y]) - 0.08 * length * t, heading, 0.5 * length, width - 0.14, 0.92, 1.40 + 0.12 * hi[8],
              label, CAR_GLASS, colour, (0.10, 0.12, 0.14), key=key)
    for i in present["bay"]:
        x, y, heading = slots.parking[i]
        t = np.array([np.cos(heading), np.sin(heading)])
        label, key, white = PERIODIC + int(i), 60000 + int(i), (0.86, 0.86, 0.84)
        c = np.array([x, y])
        b.box(c, heading, 5.3, 2.0, 0.14, 1.0, label, CAR_BODY, white, key=key)  # chassis, wheels, lights
        b.box(c - 0.6 * t, heading, 4.1, 2.0, 1.0, 2.45, label, CAR_BODY, (0.80, 0.22, 0.10), key=key + 1)  # cargo box
        b.box(c + 2.0 * t, heading, 1.3, 1.9, 1.0, 1.95, label, CAR_GLASS, white, (0.10, 0.12, 0.14), key=key)
    if slots.bins is not None:
        for k in present["bins"]:
            x, y, heading = slots.bins[k]
            colour = [(0.10, 0.30, 0.14), (0.12, 0.20, 0.45), (0.45, 0.28, 0.12), (0.20, 0.20, 0.22)][int(k) % 4]
            label = PERIODIC + n + int(k)
            b.box(np.array([x, y]), heading, 0.6, 0.7, 0.0, 1.05, label, POLE, colour, key=70000 + int(k))


def _cars(b: ShapeBuilder, seed: int, slots: DynamicSlots, time: float) -> None:
    epoch = np.floor((time + slots.park_phase_s) / slots.park_period_s).astype(np.int64)
    ids = np.arange(len(epoch))
    h = hash_unit(seed, ids[:, None], epoch[:, None], np.arange(10)[None, :])  # (n, 10) properties per car
    ordinary = slots.kinds() == SLOT_CAR
    for i in np.flatnonzero((h[:, 0] < 0.6) & ordinary):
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
