"""A robot's own recordings as ROS bags: one bag (ROS 1 ``.bag`` file or ROS 2 folder) per traversal.

Built on the pure-Python ``rosbags`` library (no ROS installation) and ``rosbags-image`` for image messages
(``sensor_msgs/Image`` and ``sensor_msgs/CompressedImage``). The user names the image topic, the odometry topic
(``nav_msgs/Odometry``) and, optionally, a ``sensor_msgs/CameraInfo`` topic whose calibration undistorts the images.

A split ROS 1 recording (``rosbag record --split``: ``run_0.bag``, ``run_1.bag``, ...) is one traversal, named
after the parts' prefix (:func:`traversal_parts`); an unfinished ``*.bag.active`` is left out with a warning.

Places: the odometry of each traversal gives its cumulative travelled distance (in the odometry's x-y plane, from
anchor to anchor ``min_step_m`` apart, so that pose noise while standing still is not distance); each
image gets the distance at its stamp (linear between odometry messages), and place k is the image nearest to
``k * place_spacing_m``, so place k of every traversal is k spacings from its start. A place whose nearest image
is more than half a spacing away is kept, with a warning naming the bag and the places; so are images outside the
odometry's time span, which are left out with a warning (``meta["odometry_coverage"]``: the share covered, per
traversal). Warnings go to ``meta["warnings"]``, as the folders loader's (rectify prints them, meta.json keeps
them). Times are the images' header stamps (UNIX seconds). Traversals are ordered by the stamp of their first
image; the first (or ``map_traversal``, by bag name) is the map.

Ground truth (optional) as in the ``folders`` format: ``ground_truth.csv`` with ``traversal,place,shift_px``, the
traversal being the bag's name (file stem or ROS 2 folder name) and place its distance in metres from the start
(``k * place_spacing_m``). Without it every non-map image is paired with the map's image of the same place, with
``gt_px`` NaN: pairs to align, not to score.

Bad input raises :class:`~landmarks.data.records.DataError` with one line naming the bag and the problem.
:func:`write_bag` writes such a bag with rosbags' own writers (the tests and benchmarks use it; so can a converter).
"""

from __future__ import annotations

import math
import re
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from landmarks.data.ground_truth import pairs_of, read_shifts
from landmarks.data.records import DataError, Dataset, ImageRecord, Pair, existing_root

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
ODOMETRY_TYPE = "nav_msgs/msg/Odometry"
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
SUPPORTED_DISTORTION = ("plumb_bob", "rational_polynomial", "")
_PLACE_TOL = 1e-6  # ground-truth places must be multiples of the spacing to this relative tolerance


@dataclass(frozen=True)
class FrameRef:
    """Where one image message lives: the bag, its topic, the bag's receive time (ns) and which of the messages
    received at that nanosecond it is (bags may hold several)."""

    bag: str
    topic: str
    timestamp_ns: int
    ordinal: int


def bag_paths(root: str | Path, warnings: list[str] | None = None) -> list[Path]:
    """The bags under ``root``: ``*.bag`` files (ROS 1) and folders with a ``metadata.yaml`` (ROS 2). An unfinished
    recording (``*.bag.active``: rosbag record was stopped before it closed the bag) is left out with a warning
    naming it (``rosbag reindex`` then renaming it repairs it), appended to ``warnings``."""
    root = existing_root(root)
    found = [p for p in sorted(root.iterdir())
             if (p.is_file() and p.suffix == ".bag") or (p.is_dir() and (p / "metadata.yaml").is_file())]
    active = [p.name for p in sorted(root.glob("*.bag.active"))]
    if active and warnings is not None:
        warnings.append(f"{root}: {len(active)} unfinished recording(s) left out ({', '.join(active[:5])}"
                        f"{', ...' if len(active) > 5 else ''}): `rosbag reindex` them and drop the .active suffix "
                        "to use them")
    for p in sorted(root.iterdir()):  # a ROS 2 recording that lost its index is refused, not silently left out
        storage = p.is_dir() and (any(p.glob("*.db3")) or any(p.glob("*.mcap")))
        if storage and not (p / "metadata.yaml").is_file():
            raise DataError(f"{p}: a ROS 2 recording folder without metadata.yaml (`ros2 bag reindex {p}` rebuilds "
                            "it), or move it out of the dataset folder")
    if not found:
        raise DataError(f"{root}: no bags (*.bag files or ROS 2 folders with metadata.yaml)")
    return found


def bag_name(path: Path) -> str:
    return path.stem if path.suffix == ".bag" else path.name


_SPLIT_PART = re.compile(r"^(?P<prefix>.+)_(?P<index>0|[1-9]\d*)\.bag$")  # rosbag's _%d: never zero-padded
SPLIT_GAP_S = 60.0  # a split recording's next part starts at once; an hour later it is another drive


def traversal_parts(bags: list[Path]) -> list[list[Path]]:
    """The bags grouped into traversals: the parts of a split ROS 1 recording (``rosbag record --split`` writes
    ``<prefix>_0.bag``, ``<prefix>_1.bag``, ...: two or more files whose indices, never zero-padded, run 0, 1, 2,
    ... without a gap) are one traversal, in index order; every other bag (``traversal_000.bag``) is a traversal of
    its own. (A split ROS 2 recording is one folder already.) Loading then checks that each part starts where the
    previous one ended, within ``SPLIT_GAP_S``."""
    groups: dict[str, dict[int, Path]] = {}
    for p in bags:
        m = _SPLIT_PART.match(p.name) if p.is_file() else None
        if m:
            groups.setdefault(m["prefix"], {})[int(m["index"])] = p
    split = {prefix: [parts[i] for i in sorted(parts)] for prefix, parts in groups.items()
             if len(parts) > 1 and sorted(parts) == list(range(len(parts)))}
    member = {p: prefix for prefix, parts in split.items() for p in parts}
    out, seen = [], set()
    for p in bags:
        if p not in member:
            out.append([p])
        elif member[p] not in seen:
            seen.add(member[p])
            out.append(split[member[p]])
    return out


def traversal_name(parts: list[Path]) -> str:
    """A traversal's name: its bag's (file stem or ROS 2 folder name), or a split recording's common prefix."""
    return bag_name(parts[0]) if len(parts) == 1 else _SPLIT_PART.match(parts[0].name)["prefix"]


def travelled_distance(xy: np.ndarray, min_step_m: float) -> np.ndarray:
    """Cumulative distance along poses ``xy`` (N x 2) that does not grow while the robot stands still: the path is
    followed from anchor to anchor, a new anchor where the pose has moved more than ``min_step_m`` from the last
    one, and each pose gets the distance of the last anchor (pose noise below the step is never summed).
    ``min_step_m`` 0: every pose is an anchor, the plain sum of the steps."""
    out = np.zeros(len(xy))
    if len(xy) == 0:
        return out
    anchor, base = xy[0], 0.0
    for i in range(1, len(xy)):
        step = float(np.hypot(*(xy[i] - anchor)))
        if step > min_step_m:
            base, anchor = base + step, xy[i]
        out[i] = base
    return out


def _open_reader(path: Path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except DataError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure to open is the bag's: one line naming it
        raise DataError(f"{path}: truncated or unreadable bag ({_reason(exc)})") from None
    return reader


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text and text[0] else type(exc).__name__


def _topic(reader, path: Path, topic: str, types: tuple[str, ...], role: str):
    topics = reader.topics
    if topic not in topics:
        have = ", ".join(f"{t} ({info.msgtype})" for t, info in sorted(topics.items())) or "none"
        raise DataError(f"{path}: no {role} topic {topic!r}; the bag has: {have}")
    msgtype = topics[topic].msgtype
    if msgtype not in types:
        raise DataError(f"{path}: topic {topic!r} is {msgtype}, expected {' or '.join(types)}")
    return [c for c in reader.connections if c.topic == topic]


def _stamp(msg) -> float:
    return float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)


def _check_monotonic(path: Path, stamps: np.ndarray, what: str) -> None:
    back = np.flatnonzero(np.diff(stamps) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise DataError(f"{path}: {what} stamps go backwards at message {i} ({stamps[i]:.9f} s after {stamps[i - 1]:.9f} s)")


@dataclass(frozen=True)
class _Traversal:
    name: str
    path: Path
    frames: list  # FrameRef per place
    times: list  # float per place
    distances: list  # odometry distance of the chosen frame, per place
    calibration: tuple | None  # (camera_matrix 3x3, distortion) or None
    compressed: bool
    odometry_coverage: float  # the share of its images that lie within the odometry's time span
    parts: tuple  # the bag files it was read from (several: a split recording)
    warnings: tuple  # lines for meta["warnings"]: images the odometry does not cover, places without a near image


def _read_part(path: Path, image_topic: str, odometry_topic: str, camera_info_topic: str | None,
               progress: bool) -> dict:
    """One bag's image stamps and references, odometry stamps and positions, first CameraInfo (streamed)."""
    reader = _open_reader(path)
    try:
        image_conns = _topic(reader, path, image_topic, IMAGE_TYPES, "image")
        odom_conns = _topic(reader, path, odometry_topic, (ODOMETRY_TYPE,), "odometry")
        info_conns = (_topic(reader, path, camera_info_topic, (CAMERA_INFO_TYPE,), "camera info")
                      if camera_info_topic else [])
        part = {"compressed": image_conns[0].msgtype.endswith("CompressedImage"), "img_t": [], "refs": [],
                "odom_t": [], "xy": [], "info": None}
        last_ts, same = None, 0
        conns = image_conns + odom_conns + info_conns
        n_total = sum(reader.topics[t].msgcount for t in {c.topic for c in conns})
        try:
            with tqdm(total=n_total, unit="msg", desc=f"scan {path.name}", leave=False, disable=not progress) as bar:
                for conn, timestamp, raw in reader.messages(connections=conns):  # streamed: bags can be large
                    bar.update()
                    if conn.topic == image_topic:
                        same = same + 1 if timestamp == last_ts else 0
                        last_ts = timestamp
                        msg = reader.deserialize(raw, conn.msgtype)
                        part["img_t"].append(_stamp(msg))
                        part["refs"].append(FrameRef(str(path), image_topic, int(timestamp), same))
                    elif conn.topic == odometry_topic:
                        msg = reader.deserialize(raw, conn.msgtype)
                        part["odom_t"].append(_stamp(msg))
                        p = msg.pose.pose.position
                        part["xy"].append((float(p.x), float(p.y)))
                    elif part["info"] is None:
                        part["info"] = reader.deserialize(raw, conn.msgtype)
        except DataError:
            raise
        except Exception as exc:  # noqa: BLE001 - a chunk or message that cannot be read: the bag is damaged
            raise DataError(f"{path}: truncated or unreadable bag ({_reason(exc)})") from None
    finally:
        reader.close()
    return part


@dataclass(frozen=True)
class RecordedImages:
    """Every image of one traversal that its odometry covers, in stamp order: its reference, UNIX stamp and odometry
    distance (m) from the first of them; what a repeat replays frame by frame (``landmarks.robot``)."""

    name: str
    path: Path
    refs: list
    stamps: np.ndarray
    distances_m: np.ndarray
    calibration: tuple | None
    compressed: bool
    odometry_coverage: float
    parts: tuple
    notes: tuple


def recorded_images(parts: list[Path], image_topic: str, odometry_topic: str, camera_info_topic: str | None,
                    progress: bool, min_step_m: float = 0.0) -> RecordedImages:
    """One traversal from its bag, or from the parts of a split recording in order (their stamps must run on:
    a part that starts before the previous one ended is refused in one line naming both)."""
    path = parts[0]
    notes = []
    read = [_read_part(p, image_topic, odometry_topic, camera_info_topic, progress) for p in parts]
    for prev, cur, a, b in zip(parts, parts[1:], read, read[1:]):
        if a["img_t"] and b["img_t"] and b["img_t"][0] < a["img_t"][-1]:
            raise DataError(f"{cur}: a part of the split recording {traversal_name(parts)!r} "
                            f"that starts before {prev.name} ends ({b['img_t'][0]:.3f} s < {a['img_t'][-1]:.3f} s)")
        if a["img_t"] and b["img_t"] and b["img_t"][0] - a["img_t"][-1] > SPLIT_GAP_S:
            raise DataError(f"{cur}: named as the next part of the split recording {traversal_name(parts)!r}, but it "
                            f"starts {b['img_t'][0] - a['img_t'][-1]:.0f} s after {prev.name} ends (a split's parts "
                            f"follow within {SPLIT_GAP_S:g} s); rename one to keep them as traversals of their own")
    img_stamps = [t for r in read for t in r["img_t"]]
    img_refs = [f for r in read for f in r["refs"]]
    odom_stamps = [t for r in read for t in r["odom_t"]]
    odom_xy = [xy for r in read for xy in r["xy"]]
    info = next((r["info"] for r in read if r["info"] is not None), None)
    compressed = read[0]["compressed"]
    if not img_stamps:
        raise DataError(f"{path}: topic {image_topic!r} holds no messages")
    if len(odom_stamps) < 2:
        raise DataError(f"{path}: topic {odometry_topic!r} holds {len(odom_stamps)} odometry messages, need at least 2")
    img_t, odom_t = np.asarray(img_stamps), np.asarray(odom_stamps)
    _check_monotonic(path, img_t, f"image ({image_topic})")
    _check_monotonic(path, odom_t, f"odometry ({odometry_topic})")
    dist = travelled_distance(np.asarray(odom_xy), min_step_m)
    inside = (img_t >= odom_t[0]) & (img_t <= odom_t[-1])
    if not inside.any():
        raise DataError(f"{path}: no image stamp lies within the odometry's time span "
                        f"({odom_t[0]:.3f}-{odom_t[-1]:.3f} s)")
    before, after = int((img_t < odom_t[0]).sum()), int((img_t > odom_t[-1]).sum())
    if before or after:
        notes.append(f"{path}: the odometry covers {odom_t[0] - img_t[0]:.2f}-{odom_t[-1] - img_t[0]:.2f} s of the "
                     f"images' {img_t[-1] - img_t[0]:.2f} s: {before} image(s) before it starts and {after} after it "
                     "ends are left out (places count from the first image the odometry covers)")
    idx = np.flatnonzero(inside)
    img_d = np.interp(img_t[idx], odom_t, dist)
    calibration = _calibration(path, info, camera_info_topic) if camera_info_topic else None
    return RecordedImages(traversal_name(parts), path, [img_refs[i] for i in idx], img_t[idx], img_d - img_d[0],
                          calibration, compressed, float(inside.mean()), tuple(str(p) for p in parts), tuple(notes))


def _scan_bag(parts: list[Path], image_topic: str, odometry_topic: str, camera_info_topic: str | None,
              place_spacing_m: float, progress: bool, min_step_m: float = 0.0) -> _Traversal:
    """One traversal's places: of its covered images (:func:`recorded_images`), the one nearest each multiple of
    ``place_spacing_m`` along the odometry."""
    rec = recorded_images(parts, image_topic, odometry_topic, camera_info_topic, progress, min_step_m)
    path, notes, img_d = rec.path, list(rec.notes), rec.distances_m
    travelled = float(img_d[-1])
    if travelled < place_spacing_m:
        raise DataError(f"{path}: the traversal covers {travelled:.3f} m between its first and last image, "
                        f"less than one place spacing ({place_spacing_m:g} m)")
    n_places = int(math.floor(travelled / place_spacing_m + 1e-9)) + 1
    targets = place_spacing_m * np.arange(n_places)
    nearest = np.abs(img_d[None, :] - targets[:, None]).argmin(axis=1)
    gaps = np.abs(img_d[nearest] - targets)
    far = np.flatnonzero(gaps > 0.5 * place_spacing_m)
    if far.size:
        listed = ", ".join(f"{k * place_spacing_m:g} m" for k in far[:5]) + (", ..." if far.size > 5 else "")
        notes.append(f"{path}: {far.size} place(s) have no image within half a spacing ({listed}; "
                     f"the farthest is {gaps.max():.2f} m away)")
    return _Traversal(rec.name, path, [rec.refs[i] for i in nearest], [float(rec.stamps[i]) for i in nearest],
                      [float(img_d[i]) for i in nearest], rec.calibration, rec.compressed, rec.odometry_coverage,
                      rec.parts, tuple(notes))


def _calibration(path: Path, info, topic: str):
    if info is None:
        raise DataError(f"{path}: topic {topic!r} holds no CameraInfo message")
    k = np.asarray(getattr(info, "k", getattr(info, "K", None)), np.float64).reshape(3, 3)
    d = np.asarray(getattr(info, "d", getattr(info, "D", None)), np.float64).reshape(-1)
    model = str(info.distortion_model)
    if model not in SUPPORTED_DISTORTION:
        raise DataError(f"{path}: CameraInfo distortion model {model!r} is not supported "
                        f"(use {', '.join(m for m in SUPPORTED_DISTORTION if m)})")
    if not np.isfinite(k).all() or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise DataError(f"{path}: CameraInfo on {topic!r} has no valid camera matrix")
    size = (int(info.width), int(info.height))
    return (k, d, size) if d.size and np.any(d != 0) else None


def decode_image(msg) -> np.ndarray:
    """An Image or CompressedImage message as H x W x 3 uint8 RGB, converted by ``rosbags-image`` from the
    message's own encoding: rgb8, bgr8, rgba8, bgra8 (alpha dropped), mono8 (grey replicated), mono16 and 16-bit
    PNG (the high byte: the format's range, never the image's own maximum), the four 8-bit Bayer patterns
    (demosaiced), yuv422 / uyvy / yuyv, and JPEG or PNG compressed images."""
    from rosbags.image import message_to_cvimage

    img = message_to_cvimage(msg, "rgb8")
    if img is None or img.size == 0:
        raise ValueError("empty image")
    return np.ascontiguousarray(img)


class BagImageReader:
    """Reads a dataset image by id from its bag (picklable for worker processes: each process opens the bags it
    needs once and keeps them open)."""

    def __init__(self, frames: dict[str, FrameRef], calibrations: dict[str, tuple | None],
                 size: tuple[int, int] | None = None) -> None:
        self.frames, self.calibrations, self.size = frames, calibrations, size
        self._readers: OrderedDict = OrderedDict()

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_readers"] = OrderedDict()
        return state

    def close(self) -> None:
        """Close the bags this process opened (they reopen on the next read)."""
        readers = self.__dict__.get("_readers") or {}
        while readers:
            _, reader = readers.popitem()
            try:
                reader.close()
            except Exception:  # noqa: BLE001 - closing a damaged bag must not hide the error that matters
                pass

    def __del__(self) -> None:
        self.close()

    def _reader(self, bag: str):
        reader = self._readers.get(bag)
        if reader is None:
            reader = self._readers[bag] = _open_reader(Path(bag))
        return reader

    def message(self, image_id: str):
        ref = self.frames[image_id]
        reader = self._reader(ref.bag)
        try:
            conns = [c for c in reader.connections if c.topic == ref.topic]
            for n, (conn, _, raw) in enumerate(reader.messages(connections=conns, start=ref.timestamp_ns,
                                                                stop=ref.timestamp_ns + 1)):
                if n == ref.ordinal:
                    return reader.deserialize(raw, conn.msgtype)
        except Exception as exc:  # noqa: BLE001
            raise DataError(f"{ref.bag}: truncated or unreadable bag ({_reason(exc)})") from None
        raise DataError(f"{ref.bag}: image message of {image_id} at {ref.timestamp_ns} ns is gone")

    def __call__(self, image_id: str) -> np.ndarray:
        ref = self.frames[image_id]
        msg = self.message(image_id)
        try:
            img = decode_image(msg)
        except Exception as exc:  # noqa: BLE001 - a corrupt payload, an unknown encoding
            raise DataError(f"{ref.bag}: image at {ref.timestamp_ns} ns on {ref.topic!r} cannot be decoded "
                            f"({_reason(exc)})") from None
        calib = self.calibrations.get(ref.bag)
        if calib is not None:
            k, d, csize = calib
            if (img.shape[1], img.shape[0]) != csize:
                raise DataError(f"{ref.bag}: CameraInfo is for {csize[0]}x{csize[1]} images, "
                                f"the image at {ref.timestamp_ns} ns is {img.shape[1]}x{img.shape[0]}")
            img = cv2.undistort(img, k, d)
        if self.size is not None and (img.shape[1], img.shape[0]) != self.size:
            raise DataError(f"{ref.bag}: image at {ref.timestamp_ns} ns is {img.shape[1]}x{img.shape[0]}, "
                            f"the dataset's images are {self.size[0]}x{self.size[1]}")
        return img


def load_rosbag(
    root: str | Path,
    image_topic: str,
    odometry_topic: str,
    name: str = "rosbag",
    camera_info_topic: str | None = None,
    place_spacing_m: float = 1.0,
    ground_truth_file: str = "ground_truth.csv",
    map_traversal: str | None = None,
    progress: bool = True,
    min_step_m: float = 0.01,
) -> Dataset:
    """One bag per traversal under ``root`` (see the module docstring), or one split recording's parts
    (:func:`traversal_parts`); images are read lazily from the bags. ``min_step_m``: the odometry's distance grows
    only once the pose has moved that far (:func:`travelled_distance`: pose noise while standing still is not
    distance). Warnings (bags left out, images the odometry misses, places without a near image) go to
    ``meta["warnings"]``, as the folders loader's do."""
    if not (_number(place_spacing_m) and place_spacing_m > 0):
        raise DataError(f"dataset.loader.place_spacing_m={place_spacing_m!r}: expected a positive number of metres")
    if not (_number(min_step_m) and 0 <= min_step_m < place_spacing_m):
        raise DataError(f"dataset.loader.min_step_m={min_step_m!r}: expected at least 0 and less than "
                        f"dataset.loader.place_spacing_m ({place_spacing_m:g} m)")
    warnings: list[str] = []
    groups = traversal_parts(bag_paths(root, warnings))
    root = Path(root)
    names = sorted(traversal_name(parts) for parts in groups)
    if map_traversal is not None and map_traversal not in names:
        raise DataError(f"dataset.loader.map_traversal={map_traversal!r}: not one of the bags in {root} "
                        f"({', '.join(names[:10])}{', ...' if len(names) > 10 else ''})")
    travs = []
    with tqdm(total=len(groups), desc=f"{name}: bags", unit="bag", disable=not progress or len(groups) < 2) as bar:
        for parts in groups:
            travs.append(_scan_bag(parts, image_topic, odometry_topic, camera_info_topic, place_spacing_m, progress,
                                   min_step_m))
            bar.update()
    names = [t.name for t in travs]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise DataError(f"{root}: two bags are named {dup!r} (a .bag file and a ROS 2 folder?)")
    travs.sort(key=lambda t: t.times[0])
    for a, b in zip(travs, travs[1:]):
        if a.times[0] == b.times[0]:
            raise DataError(f"{b.path}: starts at the same stamp as {a.path.name} ({a.times[0]:.9f} s)")
    order = [t.name for t in travs]
    map_name = map_traversal if map_traversal is not None else order[0]
    records, frames, ids = [], {}, {}
    for j, t in enumerate(travs):
        for k, (ref, time) in enumerate(zip(t.frames, t.times)):
            image_id = f"p{k:03d}_t{j:03d}"
            records.append(ImageRecord(image_id, k, j, time))
            frames[image_id] = ref
            ids[(t.name, k)] = image_id
    gt_path = root / ground_truth_file
    if gt_path.is_file():
        pairs = _pairs_with_ground_truth(gt_path, ids, order, map_name, place_spacing_m)
    else:
        pairs = _pairs_without_ground_truth(ids, order, map_name)
    calibrations = {part: t.calibration for t in travs for part in t.parts}
    probe = BagImageReader(frames, calibrations)(records[0].image_id)
    size = (probe.shape[1], probe.shape[0])
    return Dataset(name, tuple(records), tuple(pairs), size[0], size[1], BagImageReader(frames, calibrations, size),
                   meta={"source": str(root), "format": "rosbag", "traversals": order, "map_traversal": map_name,
                         "warnings": warnings + [w for t in travs for w in t.warnings],
                         "ground_truth_file": ground_truth_file,
                         "place_spacing_m": float(place_spacing_m), "ground_truth": gt_path.is_file(),
                         "compressed": any(t.compressed for t in travs),
                         "calibrated": any(t.calibration is not None for t in travs),
                         "place_distances_m": {t.name: t.distances for t in travs},
                         "odometry_coverage": {t.name: t.odometry_coverage for t in travs},
                         "bag_parts": {t.name: [Path(p).name for p in t.parts] for t in travs}})


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _pairs_without_ground_truth(ids: dict, order: list[str], map_name: str) -> list[Pair]:
    pairs = []
    for trav in order:
        if trav == map_name:
            continue
        for (t, k), query_id in sorted(ids.items(), key=lambda kv: kv[0][1]):
            if t == trav and (map_name, k) in ids:
                pairs.append(Pair(len(pairs), ids[(map_name, k)], query_id, math.nan))
    return pairs


def _pairs_with_ground_truth(gt_path: Path, ids: dict, order: list[str], map_name: str,
                             spacing: float) -> list[Pair]:
    def place_of(text: str) -> int:
        place_m = float(text)
        if not math.isfinite(place_m):
            raise ValueError(text)
        k = round(place_m / spacing)
        if abs(place_m / spacing - k) > _PLACE_TOL:
            raise DataError(f"place {text} m is not a multiple of the place spacing ({spacing:g} m)")
        return k

    return pairs_of(gt_path, read_shifts(gt_path, place_of, ids), ids, order, map_name)


def _quaternion_z(yaw: float):
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


_BAYER_OFFSETS = {"rggb": ((0, 0), (0, 1), (1, 1)), "bggr": ((1, 1), (0, 1), (0, 0)),
                  "gbrg": ((1, 0), (0, 0), (0, 1)), "grbg": ((0, 1), (0, 0), (1, 0))}  # (row, col) of R, G, B


def encode_raw(rgb: np.ndarray, encoding: str) -> tuple[np.ndarray, int]:
    """An H x W x 3 uint8 RGB image as a raw ``sensor_msgs/Image``'s bytes and step in ``encoding``, as a camera
    driver writes it: rgb8, bgr8, rgba8, bgra8 (opaque alpha), mono8, mono16 (grey x 257, little-endian),
    bayer_rggb8 / bggr8 / gbrg8 / grbg8 (the mosaic of one sample per pixel), yuv422 (UYVY, BT.601 studio range)."""
    h, w = rgb.shape[:2]
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    if encoding in ("rgb8", "bgr8", "rgba8", "bgra8"):
        img = rgb if encoding.startswith("rgb") else rgb[:, :, ::-1]
        if encoding.endswith("a8"):
            img = np.dstack([img, np.full((h, w), 255, np.uint8)])
        return np.ascontiguousarray(img).reshape(-1), img.shape[2] * w
    if encoding == "mono8":
        return grey.reshape(-1), w
    if encoding == "mono16":
        return (grey.astype("<u2") * 257).view(np.uint8).reshape(-1), 2 * w
    if encoding.startswith("bayer_") and encoding[6:10] in _BAYER_OFFSETS:
        mosaic = np.empty((h, w), np.uint8)
        for channel, (r, c) in enumerate(_BAYER_OFFSETS[encoding[6:10]]):
            mosaic[r::2, c::2] = rgb[r::2, c::2, channel]
        g_other = {"rggb": (1, 0), "bggr": (1, 0), "gbrg": (1, 1), "grbg": (1, 1)}[encoding[6:10]]
        mosaic[g_other[0]::2, g_other[1]::2] = rgb[g_other[0]::2, g_other[1]::2, 1]  # the second green site
        return mosaic.reshape(-1), w
    if encoding in ("yuv422", "uyvy"):
        if w % 2:
            raise ValueError("yuv422 needs an even width")
        # BT.601 studio range (Y 16-235), what OpenCV's UYVY decoding and camera drivers assume
        yuv = rgb.astype(np.float32) @ np.array([[0.257, -0.148, 0.439], [0.504, -0.291, -0.368],
                                                 [0.098, 0.439, -0.071]], np.float32) + np.float32([16, 128, 128])
        u = (yuv[:, 0::2, 1] + yuv[:, 1::2, 1]) / 2
        v = (yuv[:, 0::2, 2] + yuv[:, 1::2, 2]) / 2
        packed = np.empty((h, w, 2), np.uint8)
        packed[:, 0::2, 0], packed[:, 1::2, 0] = np.clip(np.round(u), 0, 255), np.clip(np.round(v), 0, 255)
        packed[:, :, 1] = np.clip(np.round(yuv[:, :, 0]), 0, 255)
        return packed.reshape(-1), 2 * w
    raise ValueError(f"encoding {encoding!r} is not one encode_raw writes")


def write_bag(path: str | Path, images, odometry, *, image_topic: str = "/camera/image_raw",
              odometry_topic: str = "/odom", camera_info_topic: str | None = None, camera_info=None,
              compressed: bool | str = False, jpeg_quality: int = 95, ros2: bool = False, frame_id: str = "camera",
              encoding: str = "rgb8") -> Path:
    """Write a traversal as a ROS 1 ``.bag`` (``ros2=False``) or a ROS 2 folder with rosbags' own writers.

    ``images``: iterable of (stamp_ns, H x W x 3 uint8 RGB) or (stamp_ns, image, receive_ns); raw messages in
    ``encoding`` (:func:`encode_raw`), compressed ones (``compressed``: True or "jpeg", or "png") in that format.
    ``odometry``: iterable of (stamp_ns, x, y, yaw) or (stamp_ns, x, y, yaw, receive_ns). ``camera_info``: (camera_matrix 3x3, distortion, (w, h)),
    published once at the first image's stamp on ``camera_info_topic``. Messages go in stamp order; the bag's
    receive time is the stamp unless given.
    """
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]

    def header(stamp_ns: int, frame: str):
        kw = dict(stamp=Time(sec=int(stamp_ns // 10**9), nanosec=int(stamp_ns % 10**9)), frame_id=frame)
        return Header(seq=0, **kw) if not ros2 else Header(**kw)

    def serialize(msg, msgtype):
        return store.serialize_cdr(msg, msgtype) if ros2 else store.serialize_ros1(msg, msgtype)

    events = []
    for stamp, img, *received in images:
        receive = int(received[0]) if received else int(stamp)
        if compressed:
            fmt = "png" if compressed == "png" else "jpeg"
            params = [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality] if fmt == "jpeg" else []
            ok, buf = cv2.imencode(".png" if fmt == "png" else ".jpg", np.ascontiguousarray(img[:, :, ::-1]), params)
            if not ok:
                raise ValueError(f"{fmt} encoding failed")
            msg = T["sensor_msgs/msg/CompressedImage"](header=header(stamp, frame_id), format=fmt,
                                                        data=buf.reshape(-1))
            events.append((receive, 1, image_topic, msg, "sensor_msgs/msg/CompressedImage"))
        else:
            h, w = img.shape[:2]
            data, step = encode_raw(img, encoding)
            msg = T["sensor_msgs/msg/Image"](header=header(stamp, frame_id), height=h, width=w, encoding=encoding,
                                              is_bigendian=0, step=step, data=data)
            events.append((receive, 1, image_topic, msg, "sensor_msgs/msg/Image"))
    for stamp, x, y, yaw, *received in odometry:
        qx, qy, qz, qw = _quaternion_z(float(yaw))
        G = T
        pose = G["geometry_msgs/msg/PoseWithCovariance"](
            pose=G["geometry_msgs/msg/Pose"](position=G["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
                                             orientation=G["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw)),
            covariance=np.zeros(36))
        twist = G["geometry_msgs/msg/TwistWithCovariance"](
            twist=G["geometry_msgs/msg/Twist"](linear=G["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                               angular=G["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36))
        msg = G["nav_msgs/msg/Odometry"](header=header(stamp, "odom"), child_frame_id="base_link", pose=pose,
                                         twist=twist)
        events.append((int(received[0]) if received else int(stamp), 0, odometry_topic, msg, ODOMETRY_TYPE))
    if camera_info is not None and camera_info_topic and events:
        k, d, (w, h) = camera_info
        first = min(e[0] for e in events if e[2] == image_topic)
        names = ("k", "d", "r", "p") if ros2 else ("K", "D", "R", "P")
        p = np.zeros(12)
        p[:3], p[4:7], p[8:11] = np.asarray(k)[0], np.asarray(k)[1], np.asarray(k)[2]
        fields = dict(zip(names, (np.asarray(k, np.float64).reshape(9), np.asarray(d, np.float64),
                                  np.eye(3).reshape(9), p)))
        roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        msg = T["sensor_msgs/msg/CameraInfo"](header=header(first, frame_id), height=h, width=w,
                                               distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi,
                                               **fields)
        events.append((first, -1, camera_info_topic, msg, CAMERA_INFO_TYPE))
    events.sort(key=lambda e: (e[0], e[1]))
    if ros2:
        from rosbags.rosbag2 import Writer

        writer = Writer(path, version=8)
    else:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    with writer:
        conns = {}
        for _, _, topic, _, msgtype in events:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
        for stamp, _, topic, msg, msgtype in events:
            writer.write(conns[topic], stamp, serialize(msg, msgtype))
    return path
