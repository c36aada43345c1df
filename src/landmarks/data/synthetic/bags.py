"""The synthetic world recorded as a robot would: one ROS bag per traversal, images and odometry along the route.

:func:`write_synthetic_bags` writes, for each traversal of a synthetic :class:`~landmarks.data.records.Dataset`, a
bag (ROS 1 file or ROS 2 folder, raw or JPEG images) whose loader (:func:`landmarks.data.rosbag.load_rosbag`)
gives back the dataset: the frame at each place is the dataset's image of that place, byte for byte, stamped at
its time; ``frames_per_place - 1`` more frames lie between places (rendered at the interpolated pose), so the
loader has to pick the right one. Odometry is dead-reckoned along the taught headings at ``odometry_per_place``
messages per spacing, so its travelled distance at place k is exactly ``k * place_spacing_m``. The ground truth
(``ground_truth.csv``) is each non-map image's shift relative to the map traversal's image of its place.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from landmarks.data.records import Dataset
from landmarks.data.rosbag import write_bag
from landmarks.data.synthetic.camera import Pose, wrap_angle
from landmarks.data.synthetic.dataset import gt_shift_px
from landmarks.data.synthetic.renderer import noise_seed_for, render


def traversal_bag_name(j: int, ros2: bool) -> str:
    return f"traversal_{j:03d}" + ("" if ros2 else ".bag")


def write_synthetic_bags(ds: Dataset, out_dir: str | Path, *, ros2: bool = False, compressed: bool = False,
                         frames_per_place: int = 2, odometry_per_place: int = 4, map_traversal: int = 0,
                         ground_truth: bool = True, camera_info: bool = False,
                         image_topic: str = "/camera/image_raw", odometry_topic: str = "/odom",
                         camera_info_topic: str = "/camera/camera_info", jpeg_quality: int = 95,
                         frame_cache: dict | None = None) -> list[Path]:
    """Write one bag per traversal of the synthetic ``ds`` into ``out_dir`` (see the module docstring).

    ``frame_cache``: a dict that keeps the rendered in-between frames, for writing the same traversals again
    (in another format) without rendering them twice."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    renderer = ds.read_image.__self__  # the dataset's SyntheticRenderer: world, camera, noise seed
    spacing = float(ds.meta["place_spacing_m"])
    by_key = {(r.traversal, r.place): r for r in ds.records}
    places = ds.places
    if len(places) < 2:
        raise ValueError("a traversal needs at least two places to be recorded as a bag")
    paths, gt_rows = [], []
    for j in ds.traversals:
        recs = [by_key[(j, i)] for i in places]
        t = np.array([r.time for r in recs])
        poses = np.array([ds.meta["poses"][r.image_id] for r in recs])
        images = []
        for i, rec in enumerate(recs):
            img = None if frame_cache is None else frame_cache.get(rec.image_id)
            if img is None:
                img = ds.read_image(rec.image_id)
                if frame_cache is not None:
                    frame_cache[rec.image_id] = img
            images.append((_ns(rec.time), img))
            if i + 1 == len(recs):
                break
            for f in range(1, frames_per_place):
                a = f / frames_per_place
                x, y = (1 - a) * poses[i, :2] + a * poses[i + 1, :2]
                h = poses[i, 2] + a * wrap_angle(poses[i + 1, 2] - poses[i, 2])
                tf = (1 - a) * t[i] + a * t[i + 1]
                key = f"{rec.image_id}+{f}"
                img = None if frame_cache is None else frame_cache.get(key)
                if img is None:
                    seed = None if renderer.noise_seed is None else noise_seed_for(renderer.noise_seed, key)
                    img = render(renderer.world, Pose(float(x), float(y), float(h)), float(tf), renderer.camera,
                                 seed)[0]
                    if frame_cache is not None:
                        frame_cache[key] = img
                images.append((_ns(tf), img))
        taught = np.unwrap([ds.meta["taught_poses"][i][2] for i in places])
        ds_m = spacing / odometry_per_place
        n_odom = (len(places) - 1) * odometry_per_place + odometry_per_place // 2  # runs on past the last place
        s = ds_m * np.arange(n_odom + 1)
        heading_mid = np.interp((s[:-1] + ds_m / 2) / spacing, np.arange(len(places)), taught)
        steps = ds_m * np.stack([np.cos(heading_mid), np.sin(heading_mid)], axis=1)
        xy = ds.meta["taught_poses"][places[0]][:2] + np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
        odom_t = t[0] + (t[1] - t[0]) * s / spacing
        yaw = np.append(heading_mid, heading_mid[-1])
        odometry = [(_ns(tt), px, py, yw) for tt, (px, py), yw in zip(odom_t, xy, yaw)]
        info = None
        if camera_info:
            cam = renderer.camera
            f_px = cam.px_per_rad
            info = (np.array([[f_px, 0, cam.width / 2], [0, f_px, cam.height / 2], [0, 0, 1]]), np.zeros(5),
                    (cam.width, cam.height))
        path = write_bag(out_dir / traversal_bag_name(j, ros2), images, odometry, image_topic=image_topic,
                         odometry_topic=odometry_topic, camera_info_topic=camera_info_topic if camera_info else None,
                         camera_info=info, compressed=compressed, jpeg_quality=jpeg_quality, ros2=ros2)
        paths.append(path)
        if j != map_traversal:
            for i, rec in zip(places, recs):
                gt = gt_shift_px(ds, by_key[(map_traversal, i)].image_id, rec.image_id)
                gt_rows.append({"traversal": Path(traversal_bag_name(j, ros2)).stem, "place": repr(i * spacing),
                                "shift_px": repr(gt)})
    if ground_truth:
        buf = io.StringIO()
        writer = csv.DictWriter(buf, ["traversal", "place", "shift_px"], lineterminator="\n")
        writer.writeheader()
        writer.writerows(gt_rows)
        (out_dir / "ground_truth.csv").write_text(buf.getvalue())
    return paths


def _ns(t: float) -> int:
    return int(round(float(t) * 1e9))
