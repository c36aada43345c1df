"""Condition labels: day / twilight / night by sun elevation, seasons, pair labels, a dataset's labels."""

from __future__ import annotations

import pytest

from landmarks.data.conditions import (SeasonConditions, SunConditions, condition_at, condition_of_elevation,
                                       image_conditions, normalise_label, pair_conditions, season_at,
                                       sun_elevation_deg)
from landmarks.data.records import Dataset, ImageRecord, Pair
from landmarks.data.synthetic import START_TIME, synthetic_dataset

MAY_DAY = 1651363200.0  # 2022-05-01 00:00 UTC


def test_elevation_thresholds():
    assert condition_of_elevation(10.0) == "day"
    assert condition_of_elevation(0.5) == "day"
    assert condition_of_elevation(-0.5) == "twilight"
    assert condition_of_elevation(-5.9) == "twilight"
    assert condition_of_elevation(-6.1) == "night"


@pytest.mark.parametrize("hour, label", [(12, "day"), (0, "night"), (2, "night"), (8, "day"), (16, "day")])
def test_conditions_at_known_hours(hour, label):
    """Latitude 50 N on 1 May (solar time = UTC): noon high, midnight deep night."""
    assert condition_at(MAY_DAY + hour * 3600, 50.0) == label


def test_dawn_passes_through_twilight_and_the_time_zone_moves_it():
    # Sunrise at 50 N in early May is near 04:30 solar time: 04:30 is twilight, 03:00 night, 05:30 day.
    assert condition_at(MAY_DAY + 3.0 * 3600, 50.0) == "night"
    assert condition_at(MAY_DAY + 4.4 * 3600, 50.0) == "twilight"
    assert condition_at(MAY_DAY + 5.5 * 3600, 50.0) == "day"
    # The same UTC time two hours east in solar time is two hours later in the day.
    assert condition_at(MAY_DAY + 3.0 * 3600, 50.0, utc_offset_h=2.0) == "day"
    assert sun_elevation_deg(MAY_DAY + 12 * 3600, 50.0) == pytest.approx(90 - 50 + 15.0, abs=1.0)


def test_seasons_of_the_real_sets():
    assert season_at(1404172800.0) == "summer"  # stromovka season_00: 2014-07-01
    assert season_at(1404172800.0 + 15724800.0) == "winter"  # season_01, half a year later
    assert [SeasonConditions()(1252368000.0 + k * 2592000.0) for k in (0, 3, 6, 9)] == [
        "autumn", "winter", "spring", "summer"]  # planetarium visits a month apart from 2009-09-08


def test_synthetic_labels_follow_the_worlds_sun_and_pairs_are_labelled():
    ds = synthetic_dataset(n_places=1, n_traversals=13, closed=True)
    labels = ds.meta["conditions"]
    hours = {r.traversal: round(r.time / 3600 % 24) for r in ds.records}
    for r in ds.records:
        assert labels[r.image_id] == ("day" if 6 <= hours[r.traversal] <= 18 else "night")
    assert ds.records[0].time == START_TIME
    m, q, label, cross = pair_conditions(ds.pairs, labels)
    assert set(m) == {"night"} and "night-day" in label and "night-night" in label
    assert all(c == (a != b) for a, b, c in zip(m, q, cross))


def test_image_conditions_prefers_the_loaders_labels_then_the_rule():
    records = (ImageRecord("a", 0, 0, MAY_DAY), ImageRecord("b", 0, 1, MAY_DAY + 12 * 3600))
    pairs = (Pair(0, "a", "b", 0.0),)
    plain = Dataset("x", records, pairs, 10, 10, lambda i: None, meta={})
    assert image_conditions(plain) is None
    assert image_conditions(plain, SunConditions(50.0)) == {"a": "night", "b": "day"}
    given = Dataset("x", records, pairs, 10, 10, lambda i: None, meta={"conditions": {"a": "wet", "b": "dry"}})
    assert image_conditions(given, SunConditions(50.0)) == {"a": "wet", "b": "dry"}
    partial = Dataset("x", records, pairs, 10, 10, lambda i: None, meta={"conditions": {"a": "wet"}})
    with pytest.raises(ValueError):
        image_conditions(partial)


def test_synthetic_labels_at_known_hours_including_twilight_and_the_default_schedule_has_none():
    """The world's sun at 50 N on 30 April: 04:30 and 19:30 (sun about -3 deg) are twilight, 03:00 night, 06:00 day. The
    default schedule (conf/dataset/synthetic.yaml: every 2 h from Saturday 04:00) has no twilight traversal: its
    04:00 and 20:00 traversals lie just below -6 deg (night), its 06:00 and 18:00 ones at about +11 deg (day)."""
    from pathlib import Path

    from omegaconf import OmegaConf

    for start_h, label in ((-1.0, "night"), (0.5, "twilight"), (2.0, "day"), (15.5, "twilight")):
        ds = synthetic_dataset(n_places=1, n_traversals=1, start_time=START_TIME + start_h * 3600)
        assert ds.meta["conditions"][ds.records[0].image_id] == label, start_h
    loader = OmegaConf.to_container(
        OmegaConf.load(Path(__file__).resolve().parents[1] / "conf/dataset/synthetic.yaml").loader, resolve=True)
    ds = synthetic_dataset(**{**{k: v for k, v in loader.items() if k != "_target_"}, "n_places": 1})
    world = ds.meta["world"]
    for r in ds.records:
        hour = round(r.time / 3600 % 24)
        elev = sun_elevation_deg(r.time, world.latitude_deg, world.utc_offset_h)
        assert ds.meta["conditions"][r.image_id] == ("day" if 6 <= hour <= 18 else "night")
        if hour in (4, 20):
            assert -7.0 < elev < -6.0


def test_labels_that_differ_in_case_or_whitespace_are_one_condition():
    """issue 33: ``Night`` and ``night`` made a same-condition pair cross-condition."""
    records = (ImageRecord("a", 0, 0, 0.0), ImageRecord("b", 0, 1, 1.0), ImageRecord("c", 0, 2, 2.0))
    pairs = (Pair(0, "a", "b", 0.0), Pair(1, "a", "c", 0.0))
    labels = {"a": "Night", "b": " night ", "c": "Late  DUSK"}
    given = Dataset("x", records, pairs, 10, 10, lambda i: None, meta={"conditions": labels})
    conditions = image_conditions(given)
    assert conditions == {"a": "night", "b": "night", "c": "late dusk"}
    _, _, label, cross = pair_conditions(pairs, conditions)
    assert label == ["night-night", "night-late dusk"] and cross == [False, True]
    assert normalise_label("\tDAY\n") == "day"
