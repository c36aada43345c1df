"""The scene's geometric primitives, as struct-of-arrays tables the renderer can ray-cast in bulk.

The world is 2.5-D: every primitive is a vertical extrusion of a 2-D shape, which is what lets the renderer cast
one ray per image column in the ground plane and fill vertical spans.

- wall: a vertical rectangle over a segment (x0, y0)-(x1, y1) between heights z0 and z1, visible from the side
  its normal points to (the right-hand side of p0 -> p1; boxes are built counter-clockwise so normals face out);
- cylinder: centre (x, y), radius r, heights z0..z1 (poles, trunks, people);
- ellipsoid: centre (x, y, z), horizontal semi-axis a, vertical semi-axis b (tree crowns, lamp heads, heads).

Each primitive also carries shading attributes: its label (see the package docstring), a material, two colours,
``N_PARAMS`` parameters and an integer key that seeds its texture hashes. Parameters 0-7 are the material's
own; the builder fills 8-9 with geometry the shaders need: walls (top height, length), cylinders (top height,
radius), ellipsoids (centre height, vertical semi-axis).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

# Materials: which shader colours a primitive.
WALL, POLE, LAMP, SIGN, TRUNK, CROWN, CAR_BODY, CAR_GLASS, PERSON, HEAD, HEDGE = range(1, 12)

# Building wall styles (params[7] of a WALL).
BRICK, PLASTER, PANEL = 0, 1, 2

N_PARAMS = 10
GEOM_COLS = {"walls": 6, "cylinders": 5, "ellipsoids": 5}


@dataclass
class Group:
    """One kind of primitive: ``geom`` (n, cols) plus per-primitive shading attributes."""

    geom: np.ndarray
    label: np.ndarray
    material: np.ndarray
    colour: np.ndarray
    colour2: np.ndarray
    params: np.ndarray
    key: np.ndarray

    def __len__(self) -> int:
        return len(self.label)

    def take(self, index) -> "Group":
        return Group(*(getattr(self, f.name)[index] for f in fields(self)))

    @staticmethod
    def concat(groups: list["Group"]) -> "Group":
        return Group(*(np.concatenate([getattr(g, f.name) for g in groups]) for f in fields(Group)))


@dataclass
class Shapes:
    """All primitives of a scene: walls, cylinders, ellipsoids. Attribute rows are indexed in that order."""

    walls: Group
    cylinders: Group
    ellipsoids: Group

    def groups(self) -> tuple[Group, Group, Group]:
        return self.walls, self.cylinders, self.ellipsoids

    def __len__(self) -> int:
        return sum(len(g) for g in self.groups())

    def attributes(self) -> Group:
        """The attribute table of all primitives in row order walls, cylinders, ellipsoids (geom left empty)."""
        return Group.concat([Group(np.zeros((len(x), 0)), *(getattr(x, f.name) for f in fields(Group)[1:]))
                             for x in self.groups()])

    @staticmethod
    def concat(parts: list["Shapes"]) -> "Shapes":
        return Shapes(*(Group.concat([getattr(p, k) for p in parts]) for k in GEOM_COLS))


class ShapeBuilder:
    """Collects primitives one by one (world generation is not performance-critical) and builds ``Shapes``."""

    def __init__(self) -> None:
        self._rows: dict[str, list[tuple]] = {k: [] for k in GEOM_COLS}

    def _add(self, kind: str, geom, label: int, material: int, colour, colour2, params, key, extra):
        p = np.zeros(N_PARAMS, np.float32)
        p[: len(params)] = params
        p[8:10] = extra
        self._rows[kind].append((tuple(geom), label, material, tuple(colour), tuple(colour2), p, key))

    def wall(self, p0, p1, z0, z1, label, material, colour, colour2=(0, 0, 0), params=(), key=0) -> None:
        length = float(np.hypot(p1[0] - p0[0], p1[1] - p0[1]))
        self._add("walls", (*p0, *p1, z0, z1), label, material, colour, colour2, params, key, (z1, length))

    def cylinder(self, c, r, z0, z1, label, material, colour, colour2=(0, 0, 0), params=(), key=0) -> None:
        self._add("cylinders", (*c, r, z0, z1), label, material, colour, colour2, params, key, (z1, r))

    def ellipsoid(self, c, a, b, label, material, colour, colour2=(0, 0, 0), params=(), key=0) -> None:
        self._add("ellipsoids", (*c, a, b), label, material, colour, colour2, params, key, (c[2], b))

    def box(self, centre, heading, length, width, z0, z1, label, material, colour, colour2=(0, 0, 0),
            params=(), key=0) -> None:
        """Four outward-facing walls of a rectangle ``length`` along ``heading`` by ``width`` across it.

        Edge i's params[0] is i: 0 right side, 1 front (the end ``heading`` points to), 2 left side, 3 back.
        """
        for i, (p0, p1) in enumerate(box_edges(centre, heading, length, width)):
            self.wall(p0, p1, z0, z1, label, material, colour, colour2, (i, *params[1:]), key)

    def build(self) -> Shapes:
        groups = []
        for kind, cols in GEOM_COLS.items():
            rows = self._rows[kind]
            if not rows:
                groups.append(_empty(cols))
                continue
            geom, label, material, colour, colour2, params, key = zip(*rows)
            groups.append(Group(np.array(geom, np.float64), np.array(label, np.int32),
                                np.array(material, np.int16), np.array(colour, np.float32),
                                np.array(colour2, np.float32), np.array(params, np.float32),
                                np.array(key, np.int64)))
        return Shapes(*groups)


def box_edges(centre, heading: float, length: float, width: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The 4 edges (p0, p1) of a rectangle, counter-clockwise, so each edge's right-hand normal points outward."""
    corners = box_corners(centre, heading, length, width)
    return list(zip(corners, np.roll(corners, -1, axis=0)))


def box_corners(centre, heading: float, length: float, width: float) -> np.ndarray:
    """Corners (4, 2) of a rectangle, counter-clockwise."""
    t = np.array([np.cos(heading), np.sin(heading)])
    n = np.array([-t[1], t[0]])
    c = np.asarray(centre, dtype=np.float64)
    hl, hw = length / 2.0, width / 2.0
    return np.array([c - hl * t - hw * n, c + hl * t - hw * n, c + hl * t + hw * n, c - hl * t + hw * n])


def _empty(cols: int) -> Group:
    return Group(np.zeros((0, cols)), np.zeros(0, np.int32), np.zeros(0, np.int16), np.zeros((0, 3), np.float32),
                 np.zeros((0, 3), np.float32), np.zeros((0, N_PARAMS), np.float32), np.zeros(0, np.int64))
