"""A procedural teach-and-repeat world and its renderer, with exact ground truth.

A street along a taught route (open or closed): buildings with windows, lamp posts, sign poles and trees on both
sides at varied distances, a distant skyline, a ground plane, sky with clouds; parked cars and pedestrians that
change with time; sun, sky, street lamps and lit windows as functions of the time of day. ``render`` draws it
from any camera pose at any time, so it can serve a closed-loop robot as well as a fixed dataset.

Frames and conventions
    World: x east, y north, z up, metres. Heading: radians, counter-clockwise from +x (turning left increases it).
    Camera: equiangular (cylindrical) projection, ``u = cx + wrap(heading - bearing) * px_per_rad`` and
    ``v = cy - fv * (z - camera_height) / r``. Turning left by d radians shifts the whole image d * px_per_rad
    columns to the RIGHT, exactly. Shifts follow the project's sign: ``gt = x(query) - x(map)``, so
    ``gt_shift_px = wrap(heading_query - heading_map) * px_per_rad`` (exact for points at infinity).
    Time: UNIX seconds; the world's local solar time is UTC + ``utc_offset_h`` (default 0).

Label images (int32, same size as the image; ``render`` returns them with the RGB):
    0 sky, 1 ground, 2 the distant skyline, 3..999 static structure instances (each building, lamp post, sign
    pole or tree its own id; windows belong to their building), >= 1000 dynamic objects: 1000 + object id
    (parked cars, then pedestrians; an id is stable per parking slot / walker); >= 100000 periodic objects (staff
    cars, service vans, wheelie bins on the clock; dynamic too). ``is_static`` (2..999), ``is_dynamic`` (>= 1000)
    and ``is_periodic`` (>= 100000) select them.

Determinism: the same seed gives the same world; the same (world, pose, time, noise seed) gives byte-identical
pixels. Dataset images are seeded from (seed, image_id).
"""

from landmarks.data.synthetic.camera import Camera, Pose, wrap_angle
from landmarks.data.synthetic.dataset import (START_TIME, SyntheticRenderer, gt_shift_px, pairs_from_ids,
                                             synthetic_dataset)
from landmarks.data.synthetic.labels import DYNAMIC, GROUND, PERIODIC, SKY, SKYLINE, is_dynamic, is_periodic, is_static
from landmarks.data.synthetic.lighting import Lighting, lighting_at
from landmarks.data.synthetic.renderer import render
from landmarks.data.synthetic.route import Route, make_route
from landmarks.data.synthetic.world import World, make_world

__all__ = [
    "Camera", "Pose", "wrap_angle", "START_TIME", "SyntheticRenderer", "gt_shift_px", "pairs_from_ids",
    "synthetic_dataset", "DYNAMIC", "GROUND", "PERIODIC", "SKY", "SKYLINE", "is_dynamic", "is_periodic",
    "is_static", "Lighting",
    "lighting_at", "render", "Route", "make_route", "World", "make_world",
]
