"""A teach-and-repeat ``Dataset`` from the synthetic world: every place of the route on every traversal.

Traversal j starts at ``start_time + j * interval_s`` and drives the route at ``speed_mps``, so place i is
captured ``i * place_spacing_m / speed_mps`` seconds later. A repeat is never at exactly the taught pose: each
image gets its own heading offset (``heading_std_deg``), lateral offset (``lateral_std_m``) and along-path offset
(``along_std_m``), seeded by the dataset seed. Images are rendered lazily and deterministically by id.

The dataset has no evaluation pairs (the split is chosen elsewhere); ``gt_shift_px`` gives the ground truth
for any two images and ``pairs_from_ids`` builds ``Pair`` records from a list of (map_id, query_id).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping

import numpy as np

from landmarks.data.conditions import condition_of_elevation
from landmarks.data.records import DataError, Dataset, ImageRecord, Pair
from landmarks.data.synthetic.camera import Camera, Pose, wrap_angle
from landmarks.data.synthetic.renderer import noise_seed_for, render
from landmarks.data.synthetic.route import make_route
from landmarks.data.synthetic.world import World, make_world

START_TIME = 1651291200.0  # 2022-04-30 04:00 UTC: a spring dawn, then day, dusk and night every 2 h
OPEN_MARGIN_M = 15.0  # an open route runs this far before the first and after the last place


def synthetic_dataset(name: str = "synthetic", seed: int = 0, n_places: int = 60, n_traversals: int = 24,
                      start_time: float = START_TIME, interval_s: float = 7200.0, width: int = 640,
                      height: int = 320, hfov_deg: float = 70.0, camera_height_m: float = 1.0,
                      place_spacing_m: float = 1.0, closed: bool = False, heading_std_deg: float = 5.0,
                      lateral_std_m: float = 0.25, along_std_m: float = 0.15, speed_mps: float = 1.0,
                      noise: bool = True, map_traversal: int | None = 0) -> Dataset:
    """Build the dataset (cheap: images render on demand through ``read_image`` / ``read_labels``).

    ``map_traversal``: the teach run; every other traversal's image of a place is paired with its image of that
    place (``gt_shift_px`` as ground truth), as a robot repeating the taught path would see it. None: no pairs.

    ``meta`` holds: poses {image_id: (x, y, heading)}, taught_poses {place: (x, y, heading)}, px_per_rad,
    hfov_deg, camera (Camera), world (World), seed, place_spacing_m, closed, conditions {image_id: day / twilight /
    night by the world's sun elevation}.
    """
    if n_places < 1 or n_traversals < 1:
        raise DataError(f"{name}: need at least one place and one traversal, got {n_places} x {n_traversals}")
    if place_spacing_m <= 0 or speed_mps <= 0 or interval_s <= 0:
        raise DataError(f"{name}: place_spacing_m, speed_mps and interval_s must be positive")
    camera = Camera(width, height, hfov_deg, camera_height_m)
    if closed:
        route, s_places = make_route(seed, n_places * place_spacing_m, True), np.arange(n_places) * place_spacing_m
    else:
        route = make_route(seed, (n_places - 1) * place_spacing_m + 2 * OPEN_MARGIN_M, False)
        s_places = OPEN_MARGIN_M + np.arange(n_places) * place_spacing_m
    world = make_world(seed, route=route)

    rng = np.random.default_rng([seed, 0xDA7A])
    shape = (n_traversals, n_places)
    heading_off = np.radians(heading_std_deg) * np.clip(rng.standard_normal(shape), -3, 3)
    lateral = lateral_std_m * np.clip(rng.standard_normal(shape), -3, 3)
    along = along_std_m * np.clip(rng.standard_normal(shape), -3, 3)
    s = s_places[None, :] + along
    xy = route.position(s) + lateral[..., None] * route.left_normal(s)
    heading = route.heading(s) + heading_off

    digits = max(3, len(str(max(n_places, n_traversals) - 1)))
    records, poses, times = [], {}, {}
    for j in range(n_traversals):
        for i in range(n_places):
            image_id = f"p{i:0{digits}d}_t{j:0{digits}d}"
            t = start_time + j * interval_s + i * place_spacing_m / speed_mps
            records.append(ImageRecord(image_id, i, j, float(t)))
            poses[image_id] = (float(xy[j, i, 0]), float(xy[j, i, 1]), float(wrap_angle(heading[j, i])))
            times[image_id] = float(t)
    tx, ty, th = route.pose(s_places)
    taught = {i: (float(tx[i]), float(ty[i]), float(th[i])) for i in range(n_places)}
    renderer = SyntheticRenderer(world, camera, poses, times, seed if noise else None)
    # Each image's light condition from the world's sun (day / twilight / night, see landmarks.data.conditions).
    conditions = {}
    for r in records:
        elev = float(np.degrees(np.arcsin(np.clip(world.lighting_at(r.time).sun_dir[2], -1.0, 1.0))))
        conditions[r.image_id] = condition_of_elevation(elev)
    state = {"poses": poses, "px_per_rad": camera.px_per_rad}
    pairs = ()
    if map_traversal is not None:
        if not 0 <= map_traversal < n_traversals:
            raise DataError(f"{name}: map_traversal {map_traversal} is not one of the {n_traversals} traversals")
        by_key = {(r.place, r.traversal): r.image_id for r in records}
        pairs = tuple(Pair(k, by_key[(i, map_traversal)], by_key[(i, j)], gt_shift_px(state, by_key[(i, map_traversal)], by_key[(i, j)]))
                      for k, (j, i) in enumerate((j, i) for j in range(n_traversals) if j != map_traversal for i in range(n_places)))
    return Dataset(
        name=name, records=tuple(records), pairs=pairs, width=width, height=height, read_image=renderer.image,
        read_labels=renderer.labels,
        meta={"poses": poses, "taught_poses": taught, "px_per_rad": camera.px_per_rad, "hfov_deg": hfov_deg,
              "camera": camera, "world": world, "seed": seed, "place_spacing_m": place_spacing_m,
              "closed": closed, "conditions": conditions},
    )


class SyntheticRenderer:
    """Renders dataset images by id (picklable, for worker processes); keeps the last few renders so that
    reading an image and then its labels renders once."""

    def __init__(self, world: World, camera: Camera, poses: dict, times: dict, noise_seed: int | None,
                 cache_size: int = 4) -> None:
        self.world, self.camera, self.poses, self.times = world, camera, poses, times
        self.noise_seed, self.cache_size = noise_seed, cache_size
        self._cache: OrderedDict[str, tuple[np.ndarray, np.ndarray]] = OrderedDict()

    def render(self, image_id: str) -> tuple[np.ndarray, np.ndarray]:
        """(rgb, labels) of an image; callers get copies, so they may modify them."""
        if image_id not in self.poses:
            raise DataError(f"synthetic: unknown image id {image_id!r}")
        hit = self._cache.get(image_id)
        if hit is None:
            seed = None if self.noise_seed is None else noise_seed_for(self.noise_seed, image_id)
            hit = render(self.world, Pose(*self.poses[image_id]), self.times[image_id], self.camera, seed)
            self._cache[image_id] = hit
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return hit[0].copy(), hit[1].copy()

    def image(self, image_id: str) -> np.ndarray:
        return self.render(image_id)[0]

    def labels(self, image_id: str) -> np.ndarray:
        return self.render(image_id)[1]

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_cache"] = OrderedDict()  # don't ship rendered images to workers
        return state


def gt_shift_px(ds_or_state: Dataset | Mapping, map_id: str, query_id: str) -> float:
    """Ground-truth shift ``x(query) - x(map)`` in pixels: the heading-induced part, exact.

    ``wrap(heading_query - heading_map) * px_per_rad``: exactly how far every point at infinity (the skyline,
    and very nearly everything far away) moves; near objects add parallax from the position offsets.
    ``ds_or_state``: a synthetic Dataset, or a mapping with "poses" {id: (x, y, heading)} and "px_per_rad".
    """
    meta = ds_or_state.meta if isinstance(ds_or_state, Dataset) else ds_or_state
    poses = meta["poses"]
    for image_id in (map_id, query_id):
        if image_id not in poses:
            raise DataError(f"synthetic: no pose for image {image_id!r}")
    return float(wrap_angle(poses[query_id][2] - poses[map_id][2]) * meta["px_per_rad"])


def pairs_from_ids(ds: Dataset, id_pairs) -> tuple[Pair, ...]:
    """``Pair`` records, numbered from 0, for (map_id, query_id) tuples, with ``gt_shift_px`` as ground truth."""
    return tuple(Pair(i, m, q, gt_shift_px(ds, m, q)) for i, (m, q) in enumerate(id_pairs))
