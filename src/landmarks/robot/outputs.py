"""What ``landmarks-repeat`` writes: one CSV row per frame, a JSON summary, and for a bag a new bag holding the
correction topic a ROS 2 node could republish.

The correction is ``geometry_msgs/msg/Vector3Stamped``, one message per aligned frame, stamped with the frame's own
stamp (its receive time: the stamp plus the latency): ``x`` the horizontal shift in evaluation pixels (the project's
sign, x(current) - x(map): positive, steer right), ``y`` the vote support, ``z`` the latency in seconds. An undecided
frame (no support) publishes shift 0, as the aligners fall back. Written with rosbags' own writers, ROS 1 or ROS 2
as the input was.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from landmarks.artifacts.atomic import write_csv_atomic
from landmarks.navigation.replay import FrameResult

CORRECTION_TYPE = "geometry_msgs/msg/Vector3Stamped"


def frames_table(results: Sequence[FrameResult]) -> pd.DataFrame:
    rows = [{**dataclasses.asdict(r), "error_px": r.error_px} for r in results]
    return pd.DataFrame(rows, columns=[f.name for f in dataclasses.fields(FrameResult)] + ["error_px"])


def write_frames_csv(path: Path, results: Sequence[FrameResult]) -> None:
    write_csv_atomic(path, frames_table(results))


def write_correction_bag(path: Path, results: Sequence[FrameResult], *, ros2: bool,
                         topic: str = "/landmarks/correction", frame_id: str = "camera") -> int:
    """The aligned frames' corrections as a bag at ``path`` (replaced if there); the number of messages."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    T = store.types
    path = Path(path)
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()
    path.parent.mkdir(parents=True, exist_ok=True)
    if ros2:
        from rosbags.rosbag2 import Writer

        writer = Writer(path, version=8)
    else:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    n = 0
    with writer:
        conn = writer.add_connection(topic, CORRECTION_TYPE, typestore=store)
        for r in results:
            if not r.aligned:
                continue
            stamp_ns = int(round(r.time * 1e9))
            kw = dict(stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
                      frame_id=frame_id)
            header = T["std_msgs/msg/Header"](**kw) if ros2 else T["std_msgs/msg/Header"](seq=n, **kw)
            shift = r.shift_px if r.ok and math.isfinite(r.shift_px) else 0.0
            msg = T[CORRECTION_TYPE](header=header, vector=T["geometry_msgs/msg/Vector3"](
                x=float(shift), y=float(r.votes), z=float(r.latency_s)))
            data = store.serialize_cdr(msg, CORRECTION_TYPE) if ros2 else store.serialize_ros1(msg, CORRECTION_TYPE)
            writer.write(conn, stamp_ns + int(round(max(r.latency_s, 0.0) * 1e9)), data)
            n += 1
    return n
