"""The rosbag dataset (issue 20) on real bag files written with rosbags' own writers: ROS 1 and ROS 2, raw and
compressed images rendered by the synthetic world along its route with their odometry. The loader gives back the
direct loader's places, times, images and shifts; bad bags end with one line naming the bag; the pipeline runs on
bags with and without ground truth."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from conftest import PROJECT_ROOT
from tiny import last_line, run_stage_inprocess

from landmarks.data.records import DataError
from landmarks.data.rosbag import load_rosbag, write_bag
from landmarks.data.synthetic import synthetic_dataset
from landmarks.data.synthetic.bags import write_synthetic_bags

TOPICS = dict(image_topic="/camera/image_raw", odometry_topic="/odom")
N_PLACES, N_TRAVERSALS = 6, 4


def world():
    return synthetic_dataset(n_places=N_PLACES, n_traversals=N_TRAVERSALS, width=320, height=160, closed=True)


@pytest.fixture(scope="module")
def direct():
    return world()


@pytest.fixture(scope="module")
def bags(tmp_path_factory, direct):
    """name -> folder of bags: ROS 1 raw, ROS 2 raw, ROS 2 compressed (JPEG), ROS 2 raw without ground truth."""
    root = tmp_path_factory.mktemp("bags")
    out = {}
    for name, kw in {"ros1_raw": dict(ros2=False), "ros2_raw": dict(ros2=True),
                     "ros2_jpeg": dict(ros2=True, compressed=True),
                     "ros2_no_gt": dict(ros2=True, compressed=True, ground_truth=False)}.items():
        write_synthetic_bags(direct, root / name, **kw)
        out[name] = root / name
    return out


def load(root, **kw):
    return load_rosbag(root, **{**TOPICS, **kw}, progress=False)


def as_tuples(records):
    return [(r.image_id, r.place, r.traversal, r.time) for r in records]


@pytest.mark.parametrize("name", ["ros1_raw", "ros2_raw"])
def test_raw_bags_give_back_the_direct_loader_bit_for_bit(bags, direct, name):
    ds = load(bags[name])
    assert as_tuples(ds.records) == as_tuples(direct.records)  # places k metres from the start, times from stamps
    assert ds.meta["place_distances_m"]["traversal_001"] == pytest.approx(list(range(N_PLACES)), abs=1e-9)
    assert (ds.width, ds.height) == (320, 160)
    for r in direct.records:
        assert np.array_equal(ds.read_image(r.image_id), direct.read_image(r.image_id)), r.image_id
    assert [(p.map_id, p.query_id, p.gt_px) for p in ds.pairs] == [(p.map_id, p.query_id, p.gt_px) for p in direct.pairs]
    assert ds.has_ground_truth and ds.meta["map_traversal"] == "traversal_000"


def test_compressed_bags_differ_by_the_codec_error_only(bags, direct):
    ds = load(bags["ros2_jpeg"])
    assert as_tuples(ds.records) == as_tuples(direct.records)
    records = list(direct.records)
    for r, other in zip(records, records[1:] + records[:1]):
        image = ds.read_image(r.image_id).astype(int)
        own = np.abs(image - direct.read_image(r.image_id)).mean()
        # JPEG at quality 95: a few grey levels (more on noisy night frames), never a different frame
        assert 0 < own < 12 and own < 0.5 * np.abs(image - direct.read_image(other.image_id)).mean(), r.image_id
    assert [p.gt_px for p in ds.pairs] == [p.gt_px for p in direct.pairs]


def test_without_ground_truth_pairs_are_to_align_not_to_score(bags, direct):
    ds = load(bags["ros2_no_gt"])
    assert not ds.has_ground_truth and all(math.isnan(p.gt_px) for p in ds.pairs)
    assert [(p.map_id, p.query_id) for p in ds.pairs] == [(p.map_id, p.query_id) for p in direct.pairs]


def test_named_map_traversal(bags):
    ds = load(bags["ros2_no_gt"], map_traversal="traversal_002")
    assert {ds.record(p.map_id).traversal for p in ds.pairs} == {2}
    with pytest.raises(DataError, match=r"^dataset.loader.map_traversal='nope': not one of the bags in .*ros2_no_gt "
                                        r"\(traversal_000, traversal_001, traversal_002, traversal_003\)$"):
        load(bags["ros2_no_gt"], map_traversal="nope")


@pytest.mark.parametrize(("kw", "expected"), [
    (dict(place_spacing_m=0), "dataset.loader.place_spacing_m=0: expected a positive number of metres"),
    (dict(place_spacing_m="abc"), "dataset.loader.place_spacing_m='abc': expected a positive number of metres"),
    (dict(min_step_m=-1), "dataset.loader.min_step_m=-1: expected at least 0 and less than "
                          "dataset.loader.place_spacing_m (1 m)"),
    (dict(min_step_m="abc"), "dataset.loader.min_step_m='abc': expected at least 0"),
])
def test_bad_loader_values_name_their_key(bags, kw, expected):
    with pytest.raises(DataError, match=f"^{re.escape(expected)}"):
        load(bags["ros2_no_gt"], **kw)


def test_a_root_that_does_not_exist_is_named(tmp_path):
    with pytest.raises(DataError, match=f"^dataset.loader.root={re.escape(str(tmp_path / 'nope'))}: folder does not "
                                        "exist$"):
        load(tmp_path / "nope")


def odometry_line(t0_ns, n, step_m=0.1, dt_ns=100_000_000):
    """Odometry along +x at 1 m/s: message m at m * step_m metres."""
    return [(t0_ns + m * dt_ns, m * step_m, 0.0, 0.0) for m in range(n)]


def frame(value, w=32, h=16):
    img = np.zeros((h, w, 3), np.uint8)
    img[..., 0] = value
    return img


def test_places_are_the_frames_nearest_each_spacing_and_gaps_warn(tmp_path):
    # odometry 0..4 m at 1 m/s; frames at 0, 0.3, 0.9, 1.2, 2.9, 3.6, 4.0 m (no frame near 2 m)
    t0 = 1_700_000_000 * 10**9
    at_m = [0.0, 0.3, 0.9, 1.2, 2.9, 3.6, 4.0]
    write_bag(tmp_path / "run.bag", [(t0 + int(d * 1e9), frame(i)) for i, d in enumerate(at_m)],
              odometry_line(t0, 41))
    ds = load(tmp_path)
    (warning,) = ds.meta["warnings"]
    assert re.search(r"run.bag: 1 place\(s\) have no image within half a spacing \(2 m", warning), warning
    picked = [int(ds.read_image(r.image_id)[0, 0, 0]) for r in ds.records]
    assert picked == [0, 2, 3, 4, 6]  # 0 m, 0.9 m, 1.2 m (0.8 m from 2 m: the warning), 2.9 m, 4.0 m
    assert [r.time for r in ds.records] == pytest.approx([1.7e9 + d for d in (0.0, 0.9, 1.2, 2.9, 4.0)], abs=1e-6)


def test_spacing_two_metres(tmp_path):
    t0 = 1_700_000_000 * 10**9
    at_m = [0.0, 1.0, 1.9, 3.0, 4.1]
    write_bag(tmp_path / "run.bag", [(t0 + int(d * 1e9), frame(i)) for i, d in enumerate(at_m)], odometry_line(t0, 45))
    ds = load(tmp_path, place_spacing_m=2.0)
    assert [int(ds.read_image(r.image_id)[0, 0, 0]) for r in ds.records] == [0, 2, 4]


def test_camera_info_undistorts(tmp_path):
    t0 = 1_700_000_000 * 10**9
    rng = np.random.default_rng(0)
    img = cv2.resize(rng.integers(0, 255, (12, 24, 3), dtype=np.uint8), (96, 48), interpolation=cv2.INTER_CUBIC)
    k, d = np.array([[80.0, 0, 48], [0, 80.0, 24], [0, 0, 1]]), np.array([-0.3, 0.1, 0.0, 0.0, 0.0])
    for ros2 in (False, True):
        folder = tmp_path / ("ros2" if ros2 else "ros1")
        write_bag(folder / ("run" if ros2 else "run.bag"), [(t0 + m * 10**9, img) for m in range(3)],
                  odometry_line(t0, 21), camera_info_topic="/camera/camera_info", camera_info=(k, d, (96, 48)),
                  ros2=ros2)
        ds = load(folder, camera_info_topic="/camera/camera_info")
        out = ds.read_image(ds.records[0].image_id)
        assert np.array_equal(out, cv2.undistort(img, k, d)) and not np.array_equal(out, img)
        assert np.array_equal(load(folder).read_image(ds.records[0].image_id), img)  # no topic named: as recorded


# --- bad input: one line naming the bag, through the rectify stage's real command line -------------------------

def _good_bag(path, ros2=False, **kw):
    t0 = 1_700_000_000 * 10**9
    images = kw.pop("images", [(t0 + m * 500_000_000, frame(10 * m)) for m in range(9)])
    odometry = kw.pop("odometry", odometry_line(t0, 41))
    return write_bag(path, images, odometry, ros2=ros2, **kw)


def _truncate(path: Path):
    f = path if path.is_file() else next(path.glob("*.db3"))
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])


T0 = 1_700_000_000 * 10**9
BAD = {
    "missing_topic": (lambda p: _good_bag(p / "run.bag", image_topic="/cam/image"),
                      "run.bag: no image topic '/camera/image_raw'; the bag has: /cam/image (sensor_msgs/msg/Image), "
                      "/odom (nav_msgs/msg/Odometry)"),
    "wrong_type": (lambda p: _good_bag(p / "run", ros2=True, image_topic="/camera/image",
                                       odometry_topic="/camera/image_raw"),
                   "run: topic '/camera/image_raw' is nav_msgs/msg/Odometry, expected sensor_msgs/msg/Image or "
                   "sensor_msgs/msg/CompressedImage"),
    "too_short": (lambda p: _good_bag(p / "run.bag", images=[(T0, frame(0)), (T0 + 400_000_000, frame(1))]),
                  "run.bag: the traversal covers 0.400 m between its first and last image, less than one place "
                  "spacing (1 m)"),
    "truncated_ros1": (lambda p: _truncate(_good_bag(p / "run.bag")), "run.bag: truncated or unreadable bag"),
    "truncated_ros2": (lambda p: _truncate(_good_bag(p / "run", ros2=True)), "run: truncated or unreadable bag"),
    "ros2_without_metadata": (lambda p: (_good_bag(p / "run", ros2=True) / "metadata.yaml").unlink(),
                              "run: a ROS 2 recording folder without metadata.yaml (`ros2 bag reindex"),
    "image_stamps_backwards": (
        lambda p: _good_bag(p / "run.bag", images=[(T0 + s, frame(i), T0 + i * 500_000_000) for i, s in
                                                   enumerate([0, 5e8, 1e9, 0.7e9, 2e9])]),
        "run.bag: image (/camera/image_raw) stamps go backwards at message 3"),
    "odometry_stamps_backwards": (
        lambda p: _good_bag(p / "run", ros2=True, odometry=[(T0 + (m if m != 7 else 3) * 10**8, 0.1 * m, 0.0, 0.0,
                                                             T0 + m * 10**8) for m in range(41)]),
        "run: odometry (/odom) stamps go backwards at message 7"),
}


def rectify_bags(root: Path, results: Path, *extra: str, command_line: bool = True):
    """The rectify stage on the bags under ``root``: through its command line, or (``command_line=False``) its
    ``run`` in this process with the same one-line error policy (``tiny.run_stage_inprocess``)."""
    args = ["dataset=rosbag", f"dataset.loader.root={root}", "dataset.name=rosbag", "rectify.width=32", "n_jobs=1"]
    if not command_line:
        return run_stage_inprocess("rectify", results, *extra, check=False, world=args)
    cmd = [sys.executable, "-m", "stages.rectify", *args, f"pipeline.results={results}", *extra]
    return subprocess.run(cmd, cwd=PROJECT_ROOT, capture_output=True, text=True)


COMMAND_LINE_CASE = "truncated_ros1"  # the exit code and stderr of the real command line; the others in-process


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_bag_is_one_line_naming_the_bag(tmp_path, case):
    make, expected = BAD[case]
    root = tmp_path / "bags"
    root.mkdir()
    _good_bag(root / "earlier.bag", images=[(T0 - 10**12 + m * 500_000_000, frame(10 * m)) for m in range(9)],
              odometry=odometry_line(T0 - 10**12, 41))  # a good traversal beside the bad one
    make(root)
    proc = rectify_bags(root, tmp_path / "results", command_line=case == COMMAND_LINE_CASE)
    assert proc.returncode == 2, f"{case}: expected a clean failure\n{proc.stderr[-2000:]}"
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    line = last_line(proc.stderr)
    assert line.startswith("error: ") and str(root) in line and expected in line, line
    assert not (tmp_path / "results").exists() or not any((tmp_path / "results").rglob("meta.json"))


def test_rectify_prints_the_bag_warnings_and_keeps_them_in_meta(tmp_path):
    """A bag loader's warning is the folders loader's: a ``warning:`` line from rectify and meta.json's
    ``warnings``, never a Python warning with a source line."""
    root = tmp_path / "bags"
    _good_bag(root / "earlier.bag", images=[(T0 - 10**12 + m * 500_000_000, frame(10 * m)) for m in range(9)],
              odometry=odometry_line(T0 - 10**12, 41))
    at_m = [0.0, 0.5, 1.0, 1.2, 2.9, 3.5, 4.0]  # no image near 2 m
    write_bag(root / "run.bag", [(T0 + int(d * 1e9), frame(i)) for i, d in enumerate(at_m)], odometry_line(T0, 41))
    proc = rectify_bags(root, tmp_path / "results", command_line=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    warned = [ln for ln in proc.stderr.splitlines() if "have no image within half a spacing" in ln]
    assert warned and all(ln.startswith(f"warning: {root / 'run.bag'}: 1 place(s)") for ln in warned), warned
    assert "BagWarning" not in proc.stderr
    meta = json.loads((tmp_path / "results" / "rosbag" / "rectified" / "meta.json").read_text())
    assert [w for w in meta["warnings"] if "have no image within half a spacing" in w] == [warned[0][9:]]


def test_rectify_stage_on_bags(tmp_path, bags):
    proc = rectify_bags(bags["ros1_raw"], tmp_path / "results", "rectify.width=320", command_line=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    meta = json.loads((tmp_path / "results" / "rosbag" / "rectified" / "meta.json").read_text())
    assert meta["n_images"] == N_PLACES * N_TRAVERSALS and meta["has_ground_truth"] is True
    assert meta["n_eval_pairs"] == N_PLACES  # the last traversal against the map


# --- the pipeline on bags --------------------------------------------------------------------------------------

def stage(name: str, root: Path, results: Path, *extra: str):
    """A stage's ``run`` in this process on the bags under ``root`` (the command line is rectify's, above)."""
    world = ["dataset=rosbag", f"dataset.loader.root={root}", "dataset.name=rosbag", "dataset.max_train_images=10",
             "rectify.width=320", "train.epochs=1", "train.warmup_iters=2", "model.weights=null", "n_jobs=1",
             "pipeline.baselines=[sift]", "pipeline.baseline.aligner=sift"]  # the one baseline it aligns
    return run_stage_inprocess(name, results, *extra, world=world)


def run_study(root: Path, results: Path) -> dict[str, subprocess.CompletedProcess]:
    """One mask method (optflow) and two aligners (its template, the SIFT baseline): cheap, every stage."""
    procs = {}
    for name in ("rectify", "generate_masks", "train", "infer"):
        procs[name] = stage(name, root, results, *([] if name == "rectify" else ["+method=optflow"]))
    stage("align", root, results, "+method=optflow", "+aligner=template")
    stage("align", root, results, "+method=none", "+aligner=sift")
    procs["score"] = stage("score", root, results)
    procs["report"] = stage("report", root, results)
    return procs


@pytest.mark.slow
def test_pipeline_on_ros1_bags_with_ground_truth(tmp_path, bags):
    results = tmp_path / "results"
    run_study(bags["ros1_raw"], results)
    root = results / "rosbag"
    scores = json.loads((root / "scores.json").read_text())
    assert set(scores) == {"none-sift", "optflow-template", "none-constant"}  # + the no-information reference
    assert all(s["n_pairs"] == N_PLACES and s["mean_error_px"] is not None for s in scores.values())
    assert scores["none-sift"]["failure_rate"] <= 0.5  # the bags align like the world they came from
    frame_ = pd.read_csv(root / "seeds" / "0" / "alignment" / "optflow-template.csv")
    assert len(frame_) == N_PLACES and frame_["gt_px"].notna().all()
    report = (root / "report.md").read_text()
    assert "Failure viewer" in report and "Table 1" in report
    stats = json.loads((root / "stats.json").read_text())
    for rep in stats["representatives"]:
        for kind in ("largest", "typical"):
            png = root / "figures" / "failures" / f"{rep}-{kind}.png"
            assert png.is_file() and f"figures/failures/{rep}-{kind}.png" in report
    from browser import check_report

    check_report(root / "report.html", min_images=4)


@pytest.mark.slow
def test_pipeline_on_ros2_bags_without_ground_truth(tmp_path, bags):
    results = tmp_path / "results"
    procs = run_study(bags["ros2_no_gt"], results)
    root = results / "rosbag"
    seed0 = root / "seeds" / "0"  # the training seed's artifacts
    assert (root / "masks" / "optflow" / "fold0.json").is_file() and (seed0 / "models" / "optflow" / "fold0.pt").is_file()
    frame_ = pd.read_csv(seed0 / "alignment" / "optflow-template.csv")
    assert len(frame_) == N_PLACES and frame_["gt_px"].isna().all() and frame_["estimate_px"].notna().all()
    scores = json.loads((root / "scores.json").read_text())
    assert all(s["ground_truth"] is False and s["mean_error_px"] is None and s["n_pairs"] == N_PLACES
               for s in scores.values())
    assert "no ground truth was given" in procs["score"].stdout
    report = (root / "report.md").read_text()
    assert "no ground truth was given" in report and "Table 1" not in report
    assert (root / "figures" / "failures" / "none-sift-typical.png").is_file()
