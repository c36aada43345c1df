"""Teach and repeat in simulation: steering sign, dead reckoning, convergence, latency, sensors, the teach-time map,
which combinations and latencies, the stage."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from confs import component

from landmarks.align.base import Alignment
from landmarks.artifacts import ArtifactError
from landmarks.data.records import DataError
from landmarks.data.synthetic import Camera, Pose, Route, make_route, make_world, render
from landmarks.navigation import (
    AlignerSensor,
    DelayQueue,
    Frame,
    NoCorrection,
    OdometryError,
    PerfectSensor,
    RepeatSettings,
    TaughtPath,
    correction_rate,
    next_start,
    repeat,
    run_metrics,
    step_errors,
    teach,
)
from landmarks.navigation.combinations import combinations_to_drive, detector_methods, fixed_latencies, latencies
from landmarks.navigation.experiment import Condition, build_sensors, driven_conditions, parse_time, teach_groups
from landmarks.navigation.route_map import RouteMap
from landmarks.types.detections import Detections

PPR = 300.0  # px per rad of an imaginary camera, for the sensors that need no images


def straight(length: float = 30.0) -> TaughtPath:
    return TaughtPath.from_route(Route(np.array([[0.0, 0.0], [length, 0.0]])))


@pytest.fixture(scope="module")
def loop() -> TaughtPath:
    return TaughtPath.from_route(make_route(0, 60.0, closed=True))


#: The repeat of these tests (their own values, not conf's: a camera at 1 Hz, no latency, no abort).
REPEAT = dict(dt_s=0.05, camera_hz=1.0, gain=0.5, along_search=0, along_gain=0.5, abort_m=100.0, latency_s=0.0)


def odometry_error(**errors) -> OdometryError:
    """A perfect robot but for ``errors``."""
    return OdometryError(**{**dict(gyro_bias_rad_s=0.0, slip_std=0.0, slip_tau_s=2.0, slip_bias_v=0.0,
                                   lateral_offset_m=0.0, heading_offset_deg=0.0), **errors})


def run(path, sensor, odometry=None, **settings):
    taught = teach(path, 1.0, 1.0, 0.0)
    sensor.teach(taught.maps)
    return repeat(taught, sensor, odometry or odometry_error(), RepeatSettings(**{**REPEAT, **settings}), 0.0, PPR)


# ---- geometry and teach -------------------------------------------------------------------------------------------


def test_replaying_the_taught_commands_without_error_stays_on_the_loop(loop):
    traj = run(loop, NoCorrection(), laps=2)
    err = step_errors(traj, loop)
    assert np.max(np.abs(err.lateral)) < 0.03 and np.max(np.abs(err.heading)) < 0.01
    assert traj.s_odo[-1] == pytest.approx(2 * loop.length, abs=0.06)
    assert set(err.lap) == {0, 1}


def test_teach_spaces_map_images_and_indexes_them_by_distance(loop):
    taught = teach(loop, 1.0, 1.0, 100.0, render=lambda pose, t, k: np.full((4, 8, 3), k, np.uint8))
    assert len(taught.maps) == 60 and taught.maps[10].s == 10.0 and taught.maps[10].time == 110.0
    assert taught.maps[7].image[0, 0, 0] == 7
    assert taught.map_index(10.4) == 10 and taught.map_index(59.7) == 0 and taught.map_index(0.2, -1) == 59
    open_taught = teach(straight(10.0), 1.0, 1.0, 0.0)
    assert len(open_taught.maps) == 11 and open_taught.map_index(12.0) == 10 and open_taught.map_index(0.0, -2) == 0


def test_signed_errors_against_the_path():
    path = straight()
    lateral, heading, s = path.errors([(5.0, 0.3), (7.0, -0.2)], [0.1, -0.05])
    np.testing.assert_allclose(lateral, [0.3, -0.2], atol=1e-9)
    np.testing.assert_allclose(heading, [0.1, -0.05], atol=1e-9)
    np.testing.assert_allclose(s, [5.0, 7.0], atol=0.03)


# ---- the steering sign ------------------------------------------------------------------------------------------


def test_a_robot_turned_left_of_the_map_is_steered_right():
    sensor = PerfectSensor(PPR)
    sensor.teach(teach(straight(), 1.0, 1.0, 0.0).maps)
    m = sensor.measure(3, Frame((3.0, 0.0, 0.1), 0.0))
    assert m.shift_px == pytest.approx(0.1 * PPR)  # the dataset's gt: wrap(h_now - h_map) * px_per_rad
    assert correction_rate(m.shift_px, PPR, gain=0.5) == pytest.approx(-0.05)  # negative: turn right
    # Parallax: a robot left of the path sees the landmark ahead to its right, and is steered back right.
    near = PerfectSensor(PPR, depth_m=10.0)
    near.teach(teach(straight(), 1.0, 1.0, 0.0).maps)
    assert near.measure(3, Frame((3.0, 0.5, 0.0), 0.0)).shift_px > 0


def test_the_renderer_agrees_with_the_sensor_sign():
    """Turning left moves the rendered scene right, which is what a positive shift means to the controller."""
    world = make_world(0, length_m=30.0)
    cam = Camera(160, 80)
    x, y, h = (float(v) for v in world.route.pose(10.0))
    base = render(world, Pose(x, y, h), 0.0, cam)[0]
    left = render(world, Pose(x, y, h + 0.05), 0.0, cam)[0]
    shift = component("aligner", "sift")(base, left).shift_px
    assert shift == pytest.approx(0.05 * cam.px_per_rad, abs=1.5)
    assert correction_rate(shift, cam.px_per_rad, 0.5) < 0


def test_a_heading_offset_is_corrected_on_a_straight_path():
    traj = run(straight(), PerfectSensor(PPR), odometry_error(heading_offset_deg=5.0), camera_hz=5.0)
    err = step_errors(traj, straight())
    assert err.heading[0] == pytest.approx(math.radians(5.0))
    assert abs(err.heading[-1]) < math.radians(0.1)


# ---- odometry only: dead reckoning ------------------------------------------------------------------------------


def test_no_correction_drifts_exactly_as_dead_reckoning_with_a_gyro_bias():
    bias, length = 0.01, 30.0
    traj = run(straight(length), NoCorrection(), odometry_error(gyro_bias_rad_s=bias))
    t = traj.t[-1]
    assert t == pytest.approx(length, abs=0.06)
    # Constant bias on a straight line: an arc of radius v / bias from the start.
    assert traj.x[-1] == pytest.approx(math.sin(bias * t) / bias, abs=1e-6)
    assert traj.y[-1] == pytest.approx((1 - math.cos(bias * t)) / bias, abs=1e-6)
    assert traj.heading[-1] == pytest.approx(bias * t, abs=1e-9)
    lateral = step_errors(traj, straight(length)).lateral
    assert lateral[-1] == pytest.approx(0.5 * bias * t**2, rel=0.03)  # the small-angle drift, 4.5 m


# ---- convergence -------------------------------------------------------------------------------------------------


DRIFT = odometry_error(gyro_bias_rad_s=0.005, slip_std=0.05, slip_tau_s=2.0, lateral_offset_m=0.8,
                      heading_offset_deg=5.0, seed=3)


def test_perfect_correction_converges_on_the_loop_despite_drift_and_offset(loop):
    traj = run(loop, PerfectSensor(PPR, depth_m=13.0), DRIFT, laps=3, camera_hz=1.0, latency_s=0.3)
    m = run_metrics(traj, loop, corridor_m=1.0)
    lap1, lap2, lap3 = m.lateral_rms_per_lap
    assert lap1 > lap2 and lap3 < 0.3  # the initial 0.8 m decays and the error stays small
    assert m.within_corridor and not m.lost and m.final_error_m < 0.6
    # Without vision the same robot leaves the corridor.
    none = run_metrics(run(loop, NoCorrection(), DRIFT, laps=3), loop, corridor_m=1.0)
    assert not none.within_corridor and none.lateral_rms_per_lap[-1] > 3 * lap3


def test_heading_only_truth_keeps_the_heading_but_not_the_offset(loop):
    """No parallax, no return: the repeat stays parallel to the path, so an initial offset persists."""
    traj = run(loop, PerfectSensor(PPR), odometry_error(lateral_offset_m=0.5), laps=1, camera_hz=2.0)
    err = step_errors(traj, loop)
    assert np.max(np.abs(err.lateral)) < 1.0 and np.sqrt(np.mean(err.lateral[-200:] ** 2)) > 0.2


def test_along_path_correction_recovers_systematic_slip():
    path = straight(40.0)
    slip = odometry_error(slip_bias_v=-0.05)  # the robot covers 5 % less ground than its wheels count
    plain = run_metrics(run(path, PerfectSensor(PPR), slip, camera_hz=1.0), path, corridor_m=1.0)
    along = run_metrics(run(path, PerfectSensor(PPR), slip, camera_hz=1.0, along_search=2), path, corridor_m=1.0)
    assert plain.final_error_m > 1.5  # 2 m short
    assert along.final_error_m < 0.7


def test_runs_are_deterministic_for_a_seed_and_fixed_latency(loop):
    a = run(loop, PerfectSensor(PPR, 13.0), DRIFT, camera_hz=1.0, latency_s=0.2)
    b = run(loop, PerfectSensor(PPR, 13.0), DRIFT, camera_hz=1.0, latency_s=0.2)
    np.testing.assert_array_equal(a.x, b.x)
    c = run(loop, PerfectSensor(PPR, 13.0), odometry_error(**{**DRIFT.__dict__, "seed": 4}), camera_hz=1.0,
            latency_s=0.2)
    assert not np.array_equal(a.x, c.x)


# ---- latency -----------------------------------------------------------------------------------------------------


def test_delay_queue_hands_out_items_once_at_their_ready_time():
    q = DelayQueue()
    q.push(1.3, "late")
    q.push(1.1, "early")
    q.push(1.1, "early too")
    assert q.pop_ready(1.0) == []
    assert q.pop_ready(1.1) == ["early", "early too"]
    assert q.pop_ready(1.2) == []
    assert q.pop_ready(5.0) == ["late"] and len(q) == 0


def test_next_measurement_waits_for_the_previous_and_the_camera():
    assert next_start(2.0, 0.05, camera_hz=5.0) == pytest.approx(2.2)  # camera-bound
    assert next_start(2.0, 0.5, camera_hz=5.0) == pytest.approx(2.5)  # compute-bound


def test_a_correction_applies_only_after_its_latency():
    traj = run(straight(), PerfectSensor(PPR), odometry_error(heading_offset_deg=5.0), camera_hz=1.0,
               latency_s=0.5, dt_s=0.05)
    nonzero = traj.t[traj.correction != 0.0]
    # The correction of the view at t = 0 holds during the step from 0.5 to 0.55 s, recorded at its end.
    assert nonzero[0] == pytest.approx(0.55)
    assert np.all(traj.correction[traj.t <= 0.5] == 0.0)
    assert traj.correction[np.argmin(np.abs(traj.t - 0.55))] == pytest.approx(-0.5 * math.radians(5.0))
    np.testing.assert_allclose(traj.measurements["t"][:3], [0.0, 1.0, 2.0], atol=1e-9)
    slow = run(straight(), PerfectSensor(PPR), camera_hz=1.0, latency_s=1.5)
    np.testing.assert_allclose(slow.measurements["t"][:3], [0.0, 1.5, 3.0], atol=1e-9)


def test_measured_latency_comes_from_the_sensor_seconds():
    class Slow(PerfectSensor):
        def measure(self, map_index, frame):
            m = super().measure(map_index, frame)
            return type(m)(m.shift_px, m.ok, 0.7, m.score)

    traj = run(straight(10.0), Slow(PPR), camera_hz=5.0, latency_s=None)
    np.testing.assert_allclose(traj.measurements["ready_t"] - traj.measurements["t"], 0.7)
    np.testing.assert_allclose(np.diff(traj.measurements["t"]), 0.7, atol=1e-9)


# ---- sensors -----------------------------------------------------------------------------------------------------


def empty_detections(images):
    return [Detections.empty(*image.shape[:2]) for image in images]


class StubLandmarkAligner:
    """Stands in for a landmark aligner: checks it got detections and reports a fixed shift."""

    uses_detections = True

    def __init__(self, shift: float) -> None:
        self.shift = shift

    def __call__(self, map_img, query_img, map_det, query_det):
        assert isinstance(map_det, Detections) and isinstance(query_det, Detections)
        return Alignment(self.shift, 7, True)


def test_landmark_sensor_detects_each_map_image_once_and_each_view_once():
    calls = []

    def detector(images):
        calls.extend(int(image[0, 0, 0]) for image in images)
        return [Detections.empty(*image.shape[:2]) for image in images]

    taught = teach(straight(10.0), 1.0, 1.0, 0.0, render=lambda pose, t, k: np.full((8, 16, 3), k, np.uint8))
    sensor = AlignerSensor(StubLandmarkAligner(4.0), detector, name="stub")
    sensor.teach(taught.maps)
    frame = Frame((2.0, 0.0, 0.0), 0.0, np.full((8, 16, 3), 200, np.uint8))
    results = [sensor.measure(i, frame) for i in (1, 2, 3)]  # an along-path search around map image 2
    assert [m.shift_px for m in results] == [4.0, 4.0, 4.0] and all(m.ok and m.score == 7 for m in results)
    assert calls == [1, 200, 2, 3]  # the view once; each map image once, on first use
    sensor.measure(2, Frame((2.0, 0.0, 0.0), 1.0, np.full((8, 16, 3), 201, np.uint8)))
    assert calls == [1, 200, 2, 3, 201]
    with pytest.raises(ValueError, match="needs a detector"):
        AlignerSensor(StubLandmarkAligner(0.0))


def test_landmark_sensor_drives_a_repeat_with_a_stub_detector():
    """The landmark code path end to end: images rendered per measurement, detections, measured seconds."""
    taught = teach(straight(8.0), 1.0, 1.0, 0.0, render=lambda pose, t, k: np.zeros((8, 16, 3), np.uint8))
    sensor = AlignerSensor(StubLandmarkAligner(0.0), empty_detections, name="stub")
    sensor.teach(taught.maps)
    frames = []

    def render_fn(pose, t, key):
        frames.append(key)
        return np.zeros((8, 16, 3), np.uint8)

    traj = repeat(taught, sensor, odometry_error(), RepeatSettings(**{**REPEAT, "camera_hz": 2.0, "latency_s": None, "abort_m": 3.0}), 0.0, PPR, render=render_fn)
    m = traj.measurements
    assert frames == list(range(len(m["t"]))) and len(frames) == 16
    assert np.all(m["seconds"] > 0) and np.all(m["ready_t"] - m["t"] == m["seconds"])


def test_sift_sensor_holds_a_drifting_robot_on_a_short_rendered_path():
    world = make_world(0, route=make_route(0, 60.0, closed=True))
    path = TaughtPath.from_route(world.route, 0.0, 12.0)
    cam = Camera(160, 80)

    def render_fn(pose, t, key):
        return render(world, Pose(*pose), t, cam, key)[0]

    taught = teach(path, 1.0, 1.0, 0.0, render=lambda pose, t, k: render_fn(pose, t, 1000 + k))
    odo = odometry_error(gyro_bias_rad_s=0.03, heading_offset_deg=3.0)
    settings = RepeatSettings(**{**REPEAT, "latency_s": 0.1, "abort_m": 3.0})
    sift = AlignerSensor(component("aligner", "sift"), name="sift")
    sift.teach(taught.maps)
    with_sift = run_metrics(repeat(taught, sift, odo, settings, 3600.0, cam.px_per_rad, render=render_fn), path, corridor_m=1.0)
    none = NoCorrection()
    none.teach(taught.maps)
    without = run_metrics(repeat(taught, none, odo, settings, 3600.0, cam.px_per_rad), path, corridor_m=1.0)
    assert with_sift.undecided < 0.3 and with_sift.shift_error_median_px < 4.0
    assert with_sift.lateral_max < 0.6 and without.lateral_max > 4 * with_sift.lateral_max


def test_sensors_sharing_a_detector_share_one_teach_map():
    """A landmark aligner and the fused one on it detect each map image once between them (one teach-time map)."""
    calls = []

    def detector(images):
        calls.extend(int(image[0, 0, 0]) for image in images)
        return empty_detections(images)

    class StubSift:
        uses_detections = False

        def __call__(self, map_img, query_img, map_det, query_det):
            assert map_det is None and query_det is None
            return Alignment(1.0, 3, True)

    aligners = {"optflow-template": StubLandmarkAligner(2.0), "optflow-fused": StubLandmarkAligner(3.0),
                "none-sift": StubSift()}
    sensors = build_sensors(["perfect", "optflow-template", "none", "optflow-fused", "none-sift"], aligners,
                            {"optflow": detector}, PPR, 13.0)
    assert list(sensors) == ["perfect", "optflow-template", "none", "optflow-fused", "none-sift"]
    assert isinstance(sensors["perfect"], PerfectSensor) and sensors["perfect"].depth_m == 13.0
    assert isinstance(sensors["none"], NoCorrection)
    assert sensors["optflow-template"].map is sensors["optflow-fused"].map
    assert sensors["optflow-template"].map is not sensors["none-sift"].map
    taught = teach(straight(6.0), 1.0, 1.0, 0.0, render=lambda pose, t, k: np.full((8, 16, 3), k, np.uint8))
    for sensor in sensors.values():
        sensor.teach(taught.maps)
    view = Frame((2.0, 0.0, 0.0), 0.0, np.full((8, 16, 3), 100, np.uint8))
    shifts = [sensors[name].measure(2, view).shift_px for name in ("optflow-template", "optflow-fused", "none-sift")]
    assert shifts == [2.0, 3.0, 1.0]
    assert calls == [2, 100, 100]  # map image 2 once for both; the view once per sensor (each runs its own network)
    sensors["optflow-fused"].teach(taught.maps)  # taught again with the same images: nothing detected again
    sensors["optflow-fused"].measure(2, view)
    assert calls == [2, 100, 100, 100]


def test_teach_map_detects_recorded_maps_at_once_and_others_on_first_use():
    calls = []

    def detector(images):
        calls.append([int(image[0, 0, 0]) for image in images])
        return empty_detections(images)

    images = {k: np.full((8, 16, 3), k, np.uint8) for k in range(3)}
    recorded = RouteMap.record(images, detector)
    assert calls == [[0, 1, 2]] and recorded.map_detections(1) is recorded.detections[1]
    lazy = RouteMap(images, detector=detector)
    assert lazy.map_detections(2) is lazy.map_detections(2) and calls == [[0, 1, 2], [2]]
    assert RouteMap(images).map_detections(0) is None  # no detector: only what was recorded
    lazy.use_images({**images, 2: images[2].copy()})  # another image under key 2: its detections are stale
    assert 2 not in lazy.detections
    lazy.map_detections(2)
    assert calls == [[0, 1, 2], [2], [2]]


# ---- which combinations, their latencies, the stage and its report ---------------------------------------------------


def test_combinations_expand_from_the_report():
    reps = ["none-sift", "optflow-template", "temporal-conv"]
    scores = {"optflow-template": {"auc_at_threshold": 0.8, "f_at_threshold": 0.9},
              "temporal-conv": {"auc_at_threshold": 0.7, "f_at_threshold": 0.95}}
    requested = ["perfect", "none", "none-sift", "representatives", "best-fused"]
    assert combinations_to_drive(requested, reps, scores, "none") == ["perfect", "none", "none-sift",
                                                                      "optflow-template", "temporal-conv",
                                                                      "optflow-fused"]
    assert combinations_to_drive(["perfect", "best-fused"], ["none-sift"], {}, "none") == ["perfect"]  # skipped
    with pytest.raises(DataError, match="'sift' is not perfect, none"):
        combinations_to_drive(["sift"], [], {}, "none")
    with pytest.raises(DataError, match="nothing to run"):
        combinations_to_drive(["best-fused"], [], {}, "none")


def test_only_mask_methods_get_a_detector():
    class StubSift:
        uses_detections = False

    aligners = {"none-sift": StubSift(), "optflow-template": StubLandmarkAligner(0.0),
                "optflow-fused": StubLandmarkAligner(0.0), "temporal-conv": StubLandmarkAligner(0.0)}
    assert detector_methods(aligners, "none") == ["optflow", "temporal"]
    with pytest.raises(DataError, match="none-template: aligner 'template' needs detections"):
        detector_methods({"none-template": StubLandmarkAligner(0.0)}, "none")


def test_latencies_measured_fixed_one_value_or_from_the_scores():
    names = ["perfect", "none", "none-sift", "optflow-template"]
    table = {"sift": 0.08, "landmark": 0.16}
    assert latencies("measured", names, table, {}) == dict.fromkeys(names) == latencies(None, names, table, {})
    assert latencies(0.25, names, table, {}) == dict.fromkeys(names, 0.25)
    assert latencies("fixed", names, table, {}) == {"perfect": 0.0, "none": 0.0, "none-sift": 0.08,
                                                    "optflow-template": 0.16}
    scores = {"none-sift": {"total_s": 0.12}, "optflow-template": {"total_s": 0.4}}
    assert latencies("scores", names, table, scores) == {"perfect": 0.0, "none": 0.0, "none-sift": 0.12,
                                                         "optflow-template": 0.4}
    with pytest.raises(DataError, match=r"x/scores.json: no timing for 'optflow-template'"):
        latencies("scores", names, table, {"none-sift": {"total_s": 0.1}}, "x/scores.json")


def test_conditions_and_times():
    assert parse_time(1651312800) == parse_time("2022-04-30T10:00:00Z") == parse_time("2022-04-30T10:00:00")
    with pytest.raises(DataError, match="'noon': not an ISO 8601 time"):
        parse_time("noon")
    conditions = [Condition("day", 0.0, 3), Condition("night", 1.0, 1)]
    assert driven_conditions(conditions, closed=True) == conditions
    assert [c.laps for c in driven_conditions(conditions, closed=False)] == [1, 1]  # an open path: once
    with pytest.raises(DataError, match="names must be unique"):
        driven_conditions([Condition("day", 0.0, 1), Condition("day", 1.0, 1)], closed=True)


def test_conditions_are_grouped_by_the_teach_they_repeat():
    day, night = 100.0, 200.0
    conditions = [Condition("afternoon", 10.0, 3), Condition("dawn", 20.0, 1, teach_time=night),
                  Condition("night", 30.0, 1), Condition("dawn2", 40.0, 1, teach_time=night)]
    groups = teach_groups(conditions, day)
    assert [(t, [c.name for c in group]) for t, group in groups] == [(day, ["afternoon", "night"]),
                                                                     (night, ["dawn", "dawn2"])]


@pytest.fixture(scope="module")
def hydra_cfg():
    from hydra import compose, initialize_config_dir

    from stages.cli import CONFIG_DIR

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        yield lambda overrides=(): compose(config_name="config", overrides=list(overrides))


def test_missing_artifacts_and_bad_combinations_stop_the_plan_in_one_line(hydra_cfg, tmp_path):
    """Every failure comes before the world is built or anything is driven: the plan checks what navigate will use."""
    from stages.cli import StageError
    from stages.navigate import run as navigate
    from stages.plan_navigation import run as plan

    def stage(*combinations):
        plan(hydra_cfg([f"pipeline.results={tmp_path}", f"navigate.combinations=[{','.join(combinations)}]"]))

    with pytest.raises(ArtifactError, match="navigation_plan.json: missing"):
        navigate(hydra_cfg([f"pipeline.results={tmp_path}"]))
    with pytest.raises(ArtifactError, match="stats.json: missing"):
        stage("perfect", "representatives")
    (tmp_path / "synthetic").mkdir()
    (tmp_path / "synthetic" / "stats.json").write_text(json.dumps({"representatives": ["none-sift", "optflow-conv"]}))
    with pytest.raises(ArtifactError, match="scores.json: missing"):
        stage("best-fused")
    with pytest.raises(ArtifactError, match=r"code/align/sift.json: missing"):
        stage("perfect", "none-sift")
    _code_digests(tmp_path)
    with pytest.raises(ArtifactError, match=r"seeds/0/models/optflow/fold0.pt: missing"):
        stage("perfect", "optflow-template")
    with pytest.raises(StageError, match="cannot compose aligner 'nosuch'"):
        stage("none-nosuch")
    with pytest.raises(StageError, match="needs detections"):
        stage("none-template")
    assert not (tmp_path / "synthetic" / "navigation").exists()


def _code_digests(results: Path) -> None:
    from hydra import compose
    from omegaconf import OmegaConf

    from stages.code import digests

    for name, digest in digests(OmegaConf.to_container(compose(config_name="study"), resolve=True)).items():
        (results / "code" / name).parent.mkdir(parents=True, exist_ok=True)
        (results / "code" / name).write_text(json.dumps(digest))


def test_a_plan_of_other_settings_stops_navigate_in_one_line(hydra_cfg, tmp_path):
    from stages.cli import StageError
    from stages.navigate import run as navigate
    from stages.plan_navigation import run as plan

    _code_digests(tmp_path)
    plan(hydra_cfg([f"pipeline.results={tmp_path}", "navigate.combinations=[perfect,none-sift]"]))
    with pytest.raises(StageError, match="navigate.combinations or navigate.repeat.latency_s changed since the plan"):
        navigate(hydra_cfg([f"pipeline.results={tmp_path}", "navigate.combinations=[perfect,none]"]))
    with pytest.raises(StageError, match="none-sift's aligner settings changed since the plan"):
        navigate(hydra_cfg([f"pipeline.results={tmp_path}", "navigate.combinations=[perfect,none-sift]",
                            "+aligner=sift", "aligner.impl.bin_px=2.0"]))


def test_stage_writes_its_outputs_and_its_report(hydra_cfg, tmp_path):
    from stages.cli import layout_of
    from stages.navigate import run as run_stage
    from stages.plan_navigation import run as plan

    cfg = hydra_cfg([f"pipeline.results={tmp_path}", "dataset.loader.width=160", "dataset.loader.height=80",
                     "navigate.path.length_m=5", "navigate.combinations=[perfect,none,none-sift]",
                     "navigate.repeat.latency_s=0.1", "navigate.repeat.camera_hz=1.0",
                     ("navigate.conditions=[{name:day,time:'2022-04-30T14:00:00Z',laps:2},"
                      "{name:dawn,time:'2022-05-01T04:30:00Z',teach:'2022-04-30T22:00:00Z'}]")])

    layout = layout_of(cfg)
    _code_digests(tmp_path)
    plan(cfg)
    run_stage(cfg)
    out = layout.navigation
    assert out == tmp_path / "synthetic" / "navigation"
    summary = json.loads((out / "summary.json").read_text())
    assert [r["run"] for r in summary["runs"]] == ["day/perfect", "day/none", "day/none-sift",
                                                   "dawn/perfect", "dawn/none", "dawn/none-sift"]
    assert summary["runs"][0]["laps"] == 1 and summary["settings"]["closed"] is False  # an open path: one lap
    teach_times = {r["condition"]: r["teach_time"] for r in summary["runs"]}
    assert teach_times == {"day": parse_time(cfg.navigate.teach_time), "dawn": parse_time("2022-04-30T22:00:00Z")}
    import pandas as pd

    steps = pd.read_csv(out / "trajectories.csv")
    assert {"run", "t", "x", "y", "heading", "lateral_error", "shift_px"} <= set(steps.columns)
    assert (out / "trajectories.png").stat().st_size > 0 and (out / "convergence.png").stat().st_size > 0
    report = (out / "report.md").read_text().splitlines()
    assert report[0].startswith("# Navigation") and any("dawn/none-sift" in line for line in report)
    assert any("dawn (2022-05-01T04:30:00Z, 1 lap, repeating a teach at 2022-04-30T22:00:00Z)" in line
               for line in report)
    assert "![navigation trajectories](trajectories.png)" in report
    header = next(line for line in report if line.startswith("- detector precision"))
    assert "commit:" in header and "config hash:" in header and "device:" in header
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 2  # both figures embedded


def test_unchanged_drives_are_read_back_and_give_the_same_outputs(hydra_cfg, tmp_path, capsys):
    """navigate's per-drive cache: a second run drives nothing and writes the same trajectories; after one
    combination's latency changes only that one is driven again; a damaged cache file is a miss, not an error."""
    from stages.cli import layout_of
    from stages.navigate import run as run_stage
    from stages.plan_navigation import run as plan

    base = [f"pipeline.results={tmp_path}", "dataset.loader.width=160", "dataset.loader.height=80",
            "navigate.path.length_m=4", "navigate.combinations=[perfect,none,none-sift]",
            "navigate.repeat.camera_hz=1.0", "navigate.conditions=[{name:day,time:'2022-04-30T14:00:00Z',laps:1}]"]
    _code_digests(tmp_path)

    def drive(*overrides) -> tuple[str, bytes]:
        cfg = hydra_cfg([*base, *overrides])
        plan(cfg)
        capsys.readouterr()
        run_stage(cfg)
        return capsys.readouterr().out, (layout_of(cfg).navigation / "trajectories.csv").read_bytes()

    first_out, first = drive()
    assert "read back" not in first_out
    cache = layout_of(hydra_cfg(base)).navigation_drives
    assert sorted(p.name.split("-")[0] for p in cache.iterdir()) == ["none", "none", "perfect"]
    again_out, again = drive()
    assert "perfect, none, none-sift read back" in again_out and again == first

    slower_out, slower = drive("navigate.latencies.sift=0.5")
    assert "perfect, none read back" in slower_out and slower != first  # none-sift driven again, later corrections
    for stored in cache.glob("none-sift-*.pkl"):
        stored.write_bytes(b"not a drive")
    damaged_out, damaged = drive()
    assert "perfect, none read back" in damaged_out and damaged == first


def test_a_drive_key_follows_the_sources_it_runs(tmp_path):
    """navigate keys its drives by the code they run, read now (``source_digests``): an edit to an imported module
    changes the key, an edit to a module nothing imports does not."""
    from landmarks.artifacts.project_sources import source_digests

    (tmp_path / "src" / "landmarks").mkdir(parents=True)
    (tmp_path / "stages").mkdir()
    (tmp_path / "src" / "landmarks" / "__init__.py").write_text("")
    (tmp_path / "src" / "landmarks" / "sensor.py").write_text("GAIN = 0.5\n")
    (tmp_path / "src" / "landmarks" / "other.py").write_text("X = 1\n")
    (tmp_path / "stages" / "__init__.py").write_text("")
    (tmp_path / "stages" / "navigate.py").write_text("def run():\n    from landmarks.sensor import GAIN\n")
    before = source_digests({"navigate": ["stages.navigate"]}, tmp_path)
    (tmp_path / "src" / "landmarks" / "other.py").write_text("X = 2\n")
    assert source_digests({"navigate": ["stages.navigate"]}, tmp_path) == before
    (tmp_path / "src" / "landmarks" / "sensor.py").write_text("GAIN = 0.6\n")
    assert source_digests({"navigate": ["stages.navigate"]}, tmp_path) != before


def test_fixed_latencies_per_combination_from_the_config():
    from omegaconf import OmegaConf

    conf = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf/navigate.yaml")
    assert conf.repeat.latency_s == "fixed"  # the default: the same trajectories on any machine
    table = {**OmegaConf.to_container(conf.latencies), "optflow-template": 0.3}
    out = fixed_latencies(table, ["perfect", "none", "none-sift", "temporal-fused", "optflow-template"])
    assert out == {"perfect": 0.0, "none": 0.0, "none-sift": conf.latencies.sift,
                   "temporal-fused": conf.latencies.landmark, "optflow-template": 0.3}


@pytest.mark.parametrize("call, line", [
    (lambda: latencies("foo", ["none-sift"], {}, {}), "navigate.repeat.latency_s='foo': must be measured, fixed"),
    (lambda: latencies("-1", ["none-sift"], {}, {}), "navigate.repeat.latency_s='-1'"),
    (lambda: combinations_to_drive(["representatives"], [], {}, "none"),
     "navigate.combinations=['representatives']: nothing to run (representatives: scores.json names none"),
    (lambda: parse_time("noon", "navigate.conditions[1].time"), "navigate.conditions[1].time='noon': not an ISO"),
    (lambda: driven_conditions([Condition("dusk", 0.0, 1), Condition("dusk", 1.0, 1)], True), "'dusk' is given twice"),
])
def test_a_bad_navigation_setting_is_one_line_naming_it(call, line):
    """Each names the setting and the value (a number that is no number was a traceback)."""
    with pytest.raises(DataError) as caught:
        call()
    assert line in str(caught.value) and "\n" not in str(caught.value)
