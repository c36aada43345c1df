"""Recordings as `rosbag record` writes them (issue 33): every image encoding the docs name, on a real image
(stromovka's) in bags written with rosbags' own writers; split ROS 1 recordings joined; odometry that covers only
part of the images reported; pose noise at a stop that is not distance; unfinished recordings named; one
ground-truth reader for the bag loader and the folders loader."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from conftest import require_shared
from test_rosbag import frame, odometry_line

from landmarks.data.imageio import read_rgb
from landmarks.data.records import DataError
from landmarks.data.rosbag import load_rosbag, travelled_distance, write_bag

TOPICS = dict(image_topic="/camera/image_raw", odometry_topic="/odom")
T0 = 1_700_000_000 * 10**9
EXACT = ["rgb8", "bgr8", "rgba8", "bgra8"]
GREY = ["mono8", "mono16"]
BAYER = ["bayer_rggb8", "bayer_bggr8", "bayer_gbrg8", "bayer_grbg8"]


def load(root, **kw):
    return load_rosbag(root, **{**TOPICS, **kw}, progress=False)


@pytest.fixture(scope="module")
def real_image():
    """A stromovka image at half size (its width even, as yuv422 needs)."""
    image = read_rgb(require_shared("stromovka") / "season_00" / "000000001.png")
    return cv2.resize(image, (image.shape[1] // 2, image.shape[0] // 2), interpolation=cv2.INTER_AREA)


def _recorded(tmp_path, image, ros2=True, **kw):
    root = tmp_path / "bags"
    write_bag(root / ("run" if ros2 else "run.bag"), [(T0 + m * 10**9, image) for m in range(3)],
              odometry_line(T0, 21), ros2=ros2, **kw)
    ds = load(root)
    return ds.read_image(ds.records[0].image_id).astype(int)


@pytest.mark.parametrize("encoding", EXACT + GREY)
def test_lossless_encodings_come_back_exactly(tmp_path, real_image, encoding):
    got = _recorded(tmp_path, real_image, encoding=encoding, ros2=encoding != "bgr8")  # bgr8 through ROS 1 too
    grey = cv2.cvtColor(real_image, cv2.COLOR_RGB2GRAY)
    want = np.repeat(grey[:, :, None], 3, axis=2) if encoding in GREY else real_image
    # mono16: grey x 257 comes back as grey: the format's range, not the image's own maximum
    assert got.shape == want.shape and np.array_equal(got, want), encoding


def test_mono16_is_scaled_by_its_range_not_by_the_brightest_pixel(tmp_path):
    image = np.full((16, 32, 3), 40, np.uint8)
    image[0, 0] = 255  # one hot pixel: scaling by the maximum would leave the rest as it is, never darken it
    dim = np.full((16, 32, 3), 40, np.uint8)
    assert _recorded(tmp_path / "hot", image, encoding="mono16")[5, 5, 0] == 40
    assert _recorded(tmp_path / "dim", dim, encoding="mono16")[5, 5, 0] == 40  # a dim image is not brightened


@pytest.mark.parametrize("encoding", BAYER)
def test_bayer_mosaics_are_demosaiced_in_their_own_pattern(tmp_path, real_image, encoding):
    got = _recorded(tmp_path, real_image, encoding=encoding)
    error = np.abs(got - real_image).mean()
    # the demosaicing error of a real image at half size: a few grey levels; a grey mosaic is far worse
    assert error < 8, (encoding, error)
    assert np.abs(got[..., 0] - got[..., 2]).mean() > 2  # colour, not a grey mosaic


def test_yuv422_and_compressed_images(tmp_path, real_image):
    assert np.abs(_recorded(tmp_path / "yuv", real_image, encoding="yuv422") - real_image).mean() < 1.5
    assert np.array_equal(_recorded(tmp_path / "png", real_image, compressed="png"), real_image)
    assert np.abs(_recorded(tmp_path / "jpeg", real_image, compressed="jpeg") - real_image).mean() < 4


def _part(path, start_m, end_m, value0=0):
    """Frames every metre from ``start_m`` to ``end_m`` at 1 m/s, odometry every 0.1 m (a part of one drive)."""
    n = round(end_m - start_m)
    images = [(T0 + int((start_m + m) * 1e9), frame(value0 + m)) for m in range(n + 1)]
    odometry = [(T0 + int((start_m + 0.1 * m) * 1e9), start_m + 0.1 * m, 0.0, 0.0) for m in range(10 * n + 1)]
    return write_bag(path, images, odometry)


def test_a_split_recording_is_one_traversal_in_part_order(tmp_path):
    root = tmp_path / "bags"
    write_bag(root / "earlier.bag", [(T0 - 10**12 + m * 10**9, frame(100 + m)) for m in range(10)],
              odometry_line(T0 - 10**12, 91))
    _part(root / "run_0.bag", 0, 4, value0=0)
    _part(root / "run_1.bag", 4.5, 9.5, value0=10)  # rosbag record --split: the drive goes on in the next file
    ds = load(root)
    assert ds.meta["traversals"] == ["earlier", "run"] and ds.meta["bag_parts"]["run"] == ["run_0.bag", "run_1.bag"]
    run = [r for r in ds.records if r.traversal == 1]
    assert len(run) == 10  # 0 .. 9 m: the second part's places are the traversal's, not a traversal of their own
    values = [int(ds.read_image(r.image_id)[0, 0, 0]) for r in run]
    assert values[:5] == [0, 1, 2, 3, 4] and values[5:] == [10, 11, 12, 13, 14]


def test_split_parts_that_overlap_in_time_are_refused_and_a_gap_in_the_indices_is_not_a_split(tmp_path):
    root = tmp_path / "overlap"
    _part(root / "run_0.bag", 0, 4)
    _part(root / "run_1.bag", 2, 6)
    with pytest.raises(DataError, match=r"run_1.bag: a part of the split recording 'run' that starts before run_0"):
        load(root)
    apart = tmp_path / "apart"
    _part(apart / "run_0.bag", 0, 4)
    _part(apart / "run_2.bag", 4.5, 9.5)
    assert load(apart).meta["traversals"] == ["run_0", "run_2"]
    padded = tmp_path / "padded"  # zero-padded indices are names, never rosbag's split parts
    _part(padded / "run_000.bag", 0, 4)
    _part(padded / "run_001.bag", 4.5, 9.5)
    assert load(padded).meta["traversals"] == ["run_000", "run_001"]
    later = tmp_path / "later"  # named as parts, but an hour apart: refused rather than joined
    _part(later / "run_0.bag", 0, 4)
    _part(later / "run_1.bag", 3600, 3604)
    with pytest.raises(DataError, match=r"run_1.bag: named as the next part of the split recording 'run', but it "
                                        r"starts 3596 s after run_0.bag ends"):
        load(later)


def test_images_outside_the_odometry_are_reported(tmp_path):
    root = tmp_path / "bags"
    # images from 0 s, odometry only from 2 s (0.2 m/s ... here 1 m/s from 2 m): the first two frames are left out
    write_bag(root / "run.bag", [(T0 + m * 10**9, frame(m)) for m in range(8)],
              [(T0 + 2 * 10**9 + m * 10**8, 2 + 0.1 * m, 0.0, 0.0) for m in range(51)])
    ds = load(root)
    (warning,) = ds.meta["warnings"]
    assert f"{root / 'run.bag'}: the odometry covers 2.00-7.00 s of the images' 7.00 s: 2 image" in warning, warning
    assert ds.meta["odometry_coverage"]["run"] == pytest.approx(6 / 8)
    assert int(ds.read_image(ds.records[0].image_id)[0, 0, 0]) == 2  # place 0 is the first covered frame


def test_pose_noise_at_a_stop_is_not_distance():
    rng = np.random.default_rng(0)
    t = np.arange(0, 30, 0.02)  # 50 Hz: 10 m at 1 m/s, a 10 s stop, 10 m more
    x = np.where(t < 10, t, np.where(t < 20, 10.0, t - 10))
    xy = np.c_[x, np.zeros_like(x)] + rng.normal(0, 1e-3, (t.size, 2))  # 1 mm of pose noise
    d = travelled_distance(xy, 0.01)
    stop = (t >= 10.05) & (t < 20)
    assert d[stop].max() - d[stop].min() < 0.01
    assert d[-1] == pytest.approx(20.0, rel=0.01) and np.all(np.diff(d) >= 0)
    plain = travelled_distance(xy, 0.0)
    assert plain[stop].max() - plain[stop].min() > 0.5  # what every place after the stop used to be moved by


def test_an_unfinished_recording_is_named(tmp_path):
    root = tmp_path / "bags"
    _part(root / "run.bag", 0, 4)
    (root / "later.bag.active").write_bytes(b"#ROSBAG V2.0\n")
    ds = load(root)
    assert ds.meta["warnings"] == [f"{root}: 1 unfinished recording(s) left out (later.bag.active): `rosbag reindex` "
                                   "them and drop the .active suffix to use them"]
    assert ds.meta["traversals"] == ["run"]


@pytest.mark.parametrize(("text", "expected"), [
    ("traversal,place,shift_px\nb,1,4\nb,1,9\n", "ground_truth.csv:3: traversal 'b' at place 1 listed twice"),
    ("traversal,place,shift_px\nb,1.5,4\n", "ground_truth.csv:2: place 1.5 m is not a multiple of the place spacing"),
    ("traversal,place,shift_px\nb,1,4,5\n", "ground_truth.csv:2: more values than the header"),
    ("traversal,place,shift_px\na,1,0\n", "ground_truth.csv: no evaluation pair"),
])
def test_bag_ground_truth_is_read_as_the_folders_loader_reads_it(tmp_path, text, expected):
    root = tmp_path / "bags"
    _part(root / "a.bag", 0, 4)
    write_bag(root / "b.bag", [(T0 + 10**12 + m * 10**9, frame(m)) for m in range(5)], odometry_line(T0 + 10**12, 41))
    (root / "ground_truth.csv").write_text(text)
    with pytest.raises(DataError, match=expected):
        load(root)


def test_bag_ground_truth_with_a_byte_order_mark_and_spaced_header(tmp_path):
    root = tmp_path / "bags"
    _part(root / "a.bag", 0, 4)
    write_bag(root / "b.bag", [(T0 + 10**12 + m * 10**9, frame(m)) for m in range(5)], odometry_line(T0 + 10**12, 41))
    (root / "ground_truth.csv").write_text("\ufefftraversal, place, shift_px\nb,1,4\nb,2,-3\n", encoding="utf-8")
    ds = load(root)
    assert ds.meta["warnings"] == [] and [p.gt_px for p in ds.pairs] == [4.0, -3.0]
