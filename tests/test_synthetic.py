"""Tests of the synthetic teach-and-repeat world, its renderer and the dataset builder (small images, fast)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from landmarks.data.records import DataError, Dataset
from landmarks.data.synthetic import (
    DYNAMIC,
    GROUND,
    SKY,
    SKYLINE,
    START_TIME,
    Camera,
    Pose,
    gt_shift_px,
    is_dynamic,
    is_static,
    make_route,
    make_world,
    pairs_from_ids,
    render,
    synthetic_dataset,
    wrap_angle,
)
from landmarks.data.synthetic.lighting import MAX_WETNESS
from landmarks.data.synthetic.renderer import noise_seed_for
from landmarks.data.synthetic.shapes import LAMP, POLE, WALL

SMALL = Camera(160, 80)
NOON = START_TIME + 8 * 3600  # 12:00 local solar time
MIDNIGHT = START_TIME + 20 * 3600  # 00:00 the next night


@pytest.fixture(scope="module")
def world():
    return make_world(seed=3, length_m=70.0)


@pytest.fixture(scope="module")
def ds():
    return synthetic_dataset(seed=1, n_places=6, n_traversals=4, width=160, height=80)


def taught_pose(world, s: float) -> Pose:
    return Pose(*(float(v) for v in world.route.pose(s)))


def test_same_seed_same_bytes_and_different_seed_differs(ds):
    again = synthetic_dataset(seed=1, n_places=6, n_traversals=4, width=160, height=80)
    for image_id in ("p000_t000", "p004_t003"):
        a = ds.read_image(image_id)
        assert a.dtype == np.uint8 and a.shape == (80, 160, 3)
        assert a.tobytes() == ds.read_image(image_id).tobytes() == again.read_image(image_id).tobytes()
        assert np.array_equal(ds.read_labels(image_id), again.read_labels(image_id))
    other = synthetic_dataset(seed=2, n_places=6, n_traversals=4, width=160, height=80)
    assert ds.read_image("p002_t001").tobytes() != other.read_image("p002_t001").tobytes()


def test_read_image_returns_a_copy(ds):
    a = ds.read_image("p001_t001")
    a[:] = 0
    assert ds.read_image("p001_t001").any()


@pytest.mark.parametrize("shift_px", [6, -9])
def test_heading_offset_shifts_the_image_exactly(world, shift_px):
    k = SMALL.px_per_rad
    for s in (12.0, 35.0):
        map_pose = taught_pose(world, s)
        query_pose = Pose(map_pose.x, map_pose.y, map_pose.heading + shift_px / k)
        m, m_lab = render(world, map_pose, NOON, SMALL)
        q, q_lab = render(world, query_pose, NOON, SMALL)
        # gt = x(query) - x(map): map column u appears at query column u + gt.
        state = {"poses": {"m": (map_pose.x, map_pose.y, map_pose.heading),
                           "q": (query_pose.x, query_pose.y, query_pose.heading)}, "px_per_rad": k}
        gt = gt_shift_px(state, "m", "q")
        assert gt == pytest.approx(shift_px, abs=1e-9)
        n = abs(shift_px)
        m_cols, q_cols = (slice(0, -n), slice(n, None)) if shift_px > 0 else (slice(n, None), slice(0, -n))
        inner = slice(2, -2)  # away from the borders
        assert np.array_equal(m[:, m_cols][:, inner], q[:, q_cols][:, inner])
        assert np.array_equal(m_lab[:, m_cols][:, inner], q_lab[:, q_cols][:, inner])
        assert not np.array_equal(m, q)


def test_turning_left_moves_the_scene_right(world):
    pose = taught_pose(world, 20.0)
    _, a = render(world, pose, NOON, SMALL)
    _, b = render(world, Pose(pose.x, pose.y, pose.heading + 10 / SMALL.px_per_rad), NOON, SMALL)
    assert np.array_equal(a[:, :-12], b[:, 10:-2])


def test_gt_shift_px_of_dataset_is_heading_difference(ds):
    k = ds.meta["px_per_rad"]
    poses = ds.meta["poses"]
    gt = gt_shift_px(ds, "p003_t000", "p003_t002")
    assert gt == pytest.approx(wrap_angle(poses["p003_t002"][2] - poses["p003_t000"][2]) * k)
    assert abs(gt) < 0.5 * ds.width  # same place: a few degrees apart
    assert gt_shift_px(ds, "p003_t002", "p003_t000") == pytest.approx(-gt)
    pairs = pairs_from_ids(ds, [("p003_t000", "p003_t002")])
    assert pairs[0].gt_px == pytest.approx(gt)
    with pytest.raises(DataError):
        gt_shift_px(ds, "p003_t000", "nope")


def test_dataset_heading_offsets_are_what_gt_says(ds):
    """Re-render a query at the map's position with the query heading: columns shift by the (rounded) gt."""
    world, camera = ds.meta["world"], ds.meta["camera"]
    mx, my, mh = ds.meta["poses"]["p002_t000"]
    gt = gt_shift_px(ds, "p002_t000", "p002_t003")
    n = int(round(gt))
    exact_heading = mh + n / camera.px_per_rad
    m, _ = render(world, (mx, my, mh), NOON, camera)
    q, _ = render(world, (mx, my, exact_heading), NOON, camera)
    if n != 0:
        a, b = (m[:, 2:-n - 2], q[:, n + 2:-2]) if n > 0 else (m[:, -n + 2:-2], q[:, 2:n - 2])
        assert np.array_equal(a, b)


def test_labels_cover_sky_ground_static_and_dynamic(world):
    found = set()
    for s in np.arange(5.0, 65.0, 6.0):
        _, labels = render(world, taught_pose(world, s), NOON, SMALL)
        assert labels.dtype == np.int32 and labels.shape == (80, 160)
        found |= {"sky"} if (labels == SKY).any() else set()
        found |= {"ground"} if (labels == GROUND).any() else set()
        found |= {"skyline"} if (labels == SKYLINE).any() else set()
        found |= {"static"} if ((labels > SKYLINE) & is_static(labels)).any() else set()
        found |= {"dynamic"} if is_dynamic(labels).any() else set()
    assert found == {"sky", "ground", "skyline", "static", "dynamic"}


def test_is_static_and_is_dynamic():
    labels = np.array([SKY, GROUND, SKYLINE, 3, 999, DYNAMIC, DYNAMIC + 7])
    assert is_static(labels).tolist() == [False, False, True, True, True, False, False]
    assert is_dynamic(labels).tolist() == [False, False, False, False, False, True, True]


def test_dynamic_objects_move_between_traversals_static_ones_do_not(world):
    changed = 0
    for s in (10.0, 25.0, 40.0, 55.0):
        pose = taught_pose(world, s)
        _, a = render(world, pose, NOON, SMALL)
        _, b = render(world, pose, NOON + 2 * 7200, SMALL)
        neither = ~is_dynamic(a) & ~is_dynamic(b)
        assert np.array_equal(a[neither], b[neither])  # static structures, sky and ground stay put
        changed += not np.array_equal(is_dynamic(a), is_dynamic(b))
    assert changed >= 3


def test_dynamic_placement_is_deterministic_in_time(world):
    pose = taught_pose(world, 30.0)
    a = render(world, pose, NOON + 123.0, SMALL)[1]
    b = render(make_world(seed=3, length_m=70.0), pose, NOON + 123.0, SMALL)[1]
    assert np.array_equal(a, b)


def test_day_is_much_brighter_than_night_and_windows_light_up(world):
    walls = world.static.walls
    buildings = np.unique(walls.label[walls.material == WALL])
    day_mean, night_mean, lit, dark, lit_sets = [], [], 0, [], []
    for s in (15.0, 35.0, 55.0):
        pose = taught_pose(world, s)
        day, _ = render(world, pose, NOON, SMALL)
        night, labels = render(world, pose, MIDNIGHT, SMALL)
        other_night, other_labels = render(world, pose, MIDNIGHT + 86400, SMALL)
        day_mean.append(day.mean())
        night_mean.append(night.mean())
        on_building = np.isin(labels, buildings)
        grey, other = night.mean(axis=2), other_night.mean(axis=2)
        lit += int((on_building & (grey > 140)).sum())  # bright spots on dark facades: lit windows
        dark.append(np.median(grey[on_building]) if on_building.any() else 0.0)
        same = on_building & (labels == other_labels)  # nothing moved in front of these pixels
        lit_sets.append((same & (grey > 140), same & (other > 140)))
    assert np.mean(day_mean) > 2.0 * np.mean(night_mean)
    assert lit > 20 and np.median(dark) < 60  # a facade in a street lamp's pool of light may be brighter
    assert any(not np.array_equal(a, b) for a, b in lit_sets)  # each night lights different windows


def _clear_skyline_top(labels: np.ndarray) -> np.ndarray:
    """Per column, the top row of the skyline where only sky lies above it (else -1)."""
    top = np.argmax(labels == SKYLINE, axis=0)
    clear = [(labels[:, c] == SKYLINE).any() and np.all(labels[: top[c], c] == SKY) for c in range(labels.shape[1])]
    return np.where(clear, top, -1)


def test_forward_motion_gives_parallax(world):
    """Moving 1 m ahead: a near lamp post moves several columns, the skyline (at infinity) not at all."""
    poles = world.static.cylinders
    pole_labels = set(poles.label[(poles.material == POLE) & (poles.geom[:, 2] < 0.1)].tolist())
    best_move, skyline_columns = 0.0, 0
    for s in np.arange(5.0, 60.0, 2.0):
        pose = taught_pose(world, s)
        ahead = Pose(pose.x + np.cos(pose.heading), pose.y + np.sin(pose.heading), pose.heading)
        _, a = render(world, pose, NOON, SMALL)
        _, b = render(world, ahead, NOON, SMALL)
        for label in pole_labels:
            ca, cb = np.nonzero(a == label)[1], np.nonzero(b == label)[1]
            if len(ca) > 20 and len(cb) > 20 and 10 < ca.mean() < 150 and 10 < cb.mean() < 150:
                best_move = max(best_move, abs(cb.mean() - ca.mean()))
        ta, tb = _clear_skyline_top(a), _clear_skyline_top(b)
        both = (ta >= 0) & (tb >= 0)
        assert np.array_equal(ta[both], tb[both])
        skyline_columns += int(both.sum())
    assert best_move > 3.0
    assert skyline_columns >= 50


def test_structures_are_never_on_the_path(world):
    route = world.route
    walls = world.static.walls.geom
    assert route.distance(walls[:, 0:2]).min() > 3.0 and route.distance(walls[:, 2:4]).min() > 3.0
    assert route.distance(world.static.cylinders.geom[:, 0:2]).min() > 3.0
    dyn = world.shapes_at(NOON).walls
    cars = dyn.label >= DYNAMIC
    assert route.distance(dyn.geom[cars, 0:2]).min() > 1.2


def test_dataset_records_are_complete_unique_and_time_ordered(ds):
    assert isinstance(ds, Dataset)
    # map pairs: traversal 0 (the teach run) with each other traversal, per place, gt from the poses
    assert len(ds.pairs) == 6 * 3 and {ds.record(p.map_id).traversal for p in ds.pairs} == {0}
    assert all(ds.record(p.map_id).place == ds.record(p.query_id).place for p in ds.pairs)
    assert all(p.gt_px == gt_shift_px(ds, p.map_id, p.query_id) for p in ds.pairs)
    assert (ds.width, ds.height) == (160, 80)
    assert len(ds.records) == 6 * 4
    assert {(r.place, r.traversal) for r in ds.records} == {(p, t) for p in range(6) for t in range(4)}
    assert len({r.image_id for r in ds.records}) == len(ds.records)
    assert ds.record("p003_t002").place == 3 and ds.record("p003_t002").traversal == 2
    assert set(ds.meta["poses"]) == {r.image_id for r in ds.records}
    for p in range(6):
        times = [ds.record(f"p{p:03d}_t{t:03d}").time for t in range(4)]
        assert all(b - a == pytest.approx(7200.0) for a, b in zip(times, times[1:]))
    for t in range(4):
        times = [ds.record(f"p{p:03d}_t{t:03d}").time for p in range(6)]
        assert all(0 < b - a < 60 for a, b in zip(times, times[1:]))
    # Repeats are never exactly at the taught pose, and not all with the same heading.
    taught = ds.meta["taught_poses"][3]
    repeat = [ds.meta["poses"][f"p003_t{t:03d}"] for t in range(4)]
    assert all(np.hypot(x - taught[0], y - taught[1]) > 0 for x, y, _ in repeat)
    assert np.std([h for _, _, h in repeat]) > np.radians(0.5)


def test_closed_route_wraps_and_open_route_has_its_length():
    loop = make_route(0, 80.0, closed=True)
    assert loop.length == pytest.approx(80.0)
    assert np.allclose(loop.position(5.0), loop.position(85.0))
    path = make_route(0, 50.0, closed=False)
    assert path.length == pytest.approx(50.0, abs=0.3)
    headings = path.heading(np.arange(0.0, 50.0, 1.0))
    assert np.ptp(np.unwrap(headings)) > np.radians(20)  # it turns


def test_closed_loop_world_renders_anywhere():
    world = make_world(seed=5, length_m=90.0, closed=True)
    for pose in [(0.0, 0.0, 0.3), (500.0, -40.0, 2.0), tuple(float(v) for v in world.route.pose(33.0))]:
        rgb, labels = render(world, pose, NOON + 1234.0, SMALL, noise_seed=7)
        assert rgb.shape == (80, 160, 3) and labels.shape == (80, 160)


def test_day_images_have_hundreds_of_sift_keypoints():
    ds = synthetic_dataset(seed=0, n_places=20, n_traversals=5)
    sift = cv2.SIFT_create()
    counts = []
    for image_id in ("p005_t004", "p015_t003"):  # 12:00 and 10:00
        small = cv2.resize(ds.read_image(image_id), (320, 160), interpolation=cv2.INTER_AREA)
        counts.append(len(sift.detect(cv2.cvtColor(small, cv2.COLOR_RGB2GRAY))))
    assert min(counts) >= 150


def _lamp_pixels(world, labels: np.ndarray) -> np.ndarray:
    """Pixels of street-lamp posts (pole and head share a label)."""
    groups = world.static.groups()
    lamp_labels = np.concatenate([g.label[g.material == LAMP] for g in groups])
    return np.isin(labels, lamp_labels)


def test_night_is_darker_noisier_and_lit_by_lamps_as_the_camera_model_says(world):
    """The same pose at noon and at midnight: the night image is darker, its sensor noise (two noise draws of the
    same scene) is several times the day's, the lamp heads are the brightest things in view and bloom into their
    surroundings, and the night's exposure is long (gain, exposure time and sensor gain at their limits)."""
    from landmarks.data.synthetic.lighting import MAX_EXPOSURE_TIME, MAX_ISO_GAIN

    day_l, night_l = world.lighting_at(NOON), world.lighting_at(MIDNIGHT)
    assert day_l.gain < 2.0 and night_l.exposure_time == MAX_EXPOSURE_TIME and night_l.iso_gain == MAX_ISO_GAIN
    noise_day, noise_night, lamp_seen = [], [], 0
    for s in (15.0, 35.0, 55.0):
        pose = taught_pose(world, s)
        day, _ = render(world, pose, NOON, SMALL, noise_seed=1)
        day2, _ = render(world, pose, NOON, SMALL, noise_seed=2)
        night, labels = render(world, pose, MIDNIGHT, SMALL, noise_seed=1)
        night2, _ = render(world, pose, MIDNIGHT, SMALL, noise_seed=2)
        assert night.mean() < 0.7 * day.mean()
        noise_day.append(np.std(day.astype(float) - day2))
        noise_night.append(np.std(night.astype(float) - night2))
        lamp = _lamp_pixels(world, labels)
        if lamp.sum() >= 4:
            lamp_seen += 1
            grey = night.mean(axis=2)
            assert np.percentile(grey[lamp], 95) > 240 > np.median(grey)  # lamp heads saturate, the scene does not
            near = cv2.dilate(lamp.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool) & ~lamp
            assert grey[near].mean() > np.median(grey)  # the glow around them
    assert lamp_seen >= 1
    assert np.mean(noise_night) > 3.0 * np.mean(noise_day)


def test_night_rendering_is_deterministic_per_seed(world):
    pose = taught_pose(world, 25.0)
    a, _ = render(world, pose, MIDNIGHT, SMALL, noise_seed=noise_seed_for(3, "x"))
    b, _ = render(make_world(seed=3, length_m=70.0), pose, MIDNIGHT, SMALL, noise_seed=noise_seed_for(3, "x"))
    assert a.tobytes() == b.tobytes()
    c, _ = render(world, pose, MIDNIGHT, SMALL, noise_seed=noise_seed_for(3, "y"))
    assert a.tobytes() != c.tobytes()


def test_sun_shadows_move_with_the_sun_and_vanish_at_night(world):
    morning, afternoon = NOON - 3 * 3600, NOON + 3 * 3600
    a = world.sun_shadow(morning, world.lighting_at(morning).sun_dir)
    b = world.sun_shadow(afternoon, world.lighting_at(afternoon).sun_dir)
    assert a is not None and b is not None and 0.01 < a.mean() < 0.5 and 0.01 < b.mean() < 0.5
    assert np.abs(a - b).mean() > 0.5 * min(a.mean(), b.mean())  # not the same shadows
    assert world.sun_shadow(MIDNIGHT, world.lighting_at(MIDNIGHT).sun_dir) is None
    # The rendered ground shows them. At 09:00 and 15:00 the sun is equally high, so without cast shadows the
    # (flat, sun-lit) ground would look the same; with them, a good share of it differs.
    pose = taught_pose(world, 35.0)
    im_a, lab = render(world, pose, morning, SMALL)
    im_b, _ = render(world, pose, afternoon, SMALL)
    ground = lab == GROUND
    diff = np.abs(im_a.mean(axis=2) - im_b.mean(axis=2))[ground]
    assert np.mean(diff > 15) > 0.05


def test_a_rainy_day_is_wet_darker_and_flatter(world):
    """World seed 3: the first day is dry, the fourth (cloudiness 0.84) rainy: its ground shows less texture (local
    contrast; the auto exposure makes up for the darker ground and the missing sun, so it is not darker in the
    image), and the image as a whole has lower contrast (haze, no sun)."""
    dry, wet = NOON, NOON + 3 * 86400
    assert world.lighting_at(dry).wetness == 0.0 and world.lighting_at(wet).wetness > 0.9 * MAX_WETNESS
    pose = taught_pose(world, 35.0)
    a, lab = render(world, pose, dry, SMALL)
    b, _ = render(world, pose, wet, SMALL)
    ga, gb = a.mean(axis=2), b.mean(axis=2)
    ground = lab == GROUND
    assert gb.std() < ga.std()

    def texture(g):
        return np.abs(g - cv2.GaussianBlur(g, (0, 0), 1.5))[ground].mean()

    assert texture(gb) < 0.8 * texture(ga)


def test_periodic_objects_come_and_go_on_the_clock_deterministically_per_seed(world):
    """Staff cars stand in their slots for the work shift (08:00-16:00), the service van at its bay on its 6 h
    round (00, 06, 12, 18 h), wheelie bins at the kerb overnight (19:00-07:00); each day's times vary a little,
    never past these hours. The same seed gives the same objects at the same times; they are labelled dynamic
    and periodic, never static."""
    from landmarks.data.synthetic import PERIODIC, is_periodic
    from landmarks.data.synthetic.dynamic import SLOT_BAY, SLOT_STAFF, periodic_present

    kinds = world.slots.kinds()
    staff, bay = set(np.flatnonzero(kinds == SLOT_STAFF)), set(np.flatnonzero(kinds == SLOT_BAY))
    assert staff and bay and len(world.slots.bins)
    day0 = START_TIME - 4 * 3600  # local midnight before the first traversal (solar time = UTC)
    for day in range(3):
        def at(hour, day=day):
            return periodic_present(world.seed, world.slots, day0 + (24 * day + hour) * 3600.0)

        for hour in (10.0, 12.0, 14.0):
            assert set(at(hour)["staff"]) == staff and not len(at(hour)["bins"])
        for hour in (0.0, 2.0, 4.0, 21.0, 23.0):
            assert not len(at(hour)["staff"]) and len(at(hour)["bins"]) == len(world.slots.bins)
        for hour in (0.0, 6.0, 12.0, 18.0):
            assert set(at(hour)["bay"]) == bay
        for hour in (3.0, 9.0, 15.0, 21.0):
            assert not len(at(hour)["bay"])
    noon, night = day0 + 12 * 3600.0, day0 + 26 * 3600.0
    labels_noon = world.shapes_at(noon).walls.label
    labels_night = world.shapes_at(night).walls.label
    assert is_periodic(labels_noon).any() and is_dynamic(labels_noon[labels_noon >= PERIODIC]).all()
    assert not is_static(np.concatenate([labels_noon, labels_night])[
        is_periodic(np.concatenate([labels_noon, labels_night]))]).any()
    again = make_world(seed=3, length_m=70.0)
    for t in (noon, night, noon + 86400 + 1800):
        a, b = periodic_present(3, world.slots, t), periodic_present(3, again.slots, t)
        assert all(np.array_equal(a[k], b[k]) for k in a)
    assert np.array_equal(again.slots.kinds(), kinds) and np.array_equal(again.slots.bins, world.slots.bins)
    other = make_world(seed=4, length_m=70.0)
    assert not (np.array_equal(other.slots.kinds(), kinds) and other.slots.bins.shape == world.slots.bins.shape
                and np.allclose(other.slots.bins, world.slots.bins))


def test_a_periodic_object_is_in_the_image_when_it_is_out_and_gone_when_it_is_in(world):
    """Look at the service van's bay and at a staff slot from the road at 12:00 (a round, the shift) and at 16:45
    (the staff gone, the van not yet back, the bins not yet out): periodic labels in view, then none."""
    from landmarks.data.synthetic import is_periodic
    from landmarks.data.synthetic.dynamic import SLOT_BAY, SLOT_STAFF

    day0 = START_TIME - 4 * 3600
    for kind, on_h, off_h in ((SLOT_BAY, 12.0, 16.75), (SLOT_STAFF, 12.0, 16.75)):
        i = int(np.flatnonzero(world.slots.kinds() == kind)[0])
        x, y, _ = world.slots.parking[i]
        s = float(world.route.nearest(np.array([[x, y]]))[1][0])
        pose = taught_pose(world, s)
        facing = float(np.arctan2(y - pose.y, x - pose.x))  # look at the slot
        pose = Pose(pose.x, pose.y, facing)
        _, on = render(world, pose, day0 + on_h * 3600, SMALL)
        _, off = render(world, pose, day0 + off_h * 3600, SMALL)
        assert is_periodic(on).mean() > 0.01 and not is_periodic(off).any()
