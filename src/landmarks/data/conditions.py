"""Condition labels of images and pairs: what the light (or the season) was when an image was taken.

The study's question is about alignment *across* conditions (a daylight repeat of a night map). Every image gets
a condition label and every pair ``"<map condition>-<query condition>"``; a pair is cross-condition when the two
differ.

- By sun elevation (the synthetic world, or any recording with a time and a place on Earth): ``day`` above the
  horizon, ``twilight`` between 0 and -6 degrees (civil twilight), ``night`` below.
- By season (the real sets, visited over months): meteorological seasons of the month (northern hemisphere).
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta, timezone

DAY, TWILIGHT, NIGHT = "day", "twilight", "night"
TWILIGHT_DEG = -6.0  # civil twilight ends at this sun elevation
SEASONS = {12: "winter", 1: "winter", 2: "winter", 3: "spring", 4: "spring", 5: "spring",
           6: "summer", 7: "summer", 8: "summer", 9: "autumn", 10: "autumn", 11: "autumn"}


def condition_of_elevation(elevation_deg: float) -> str:
    """``day`` (sun above the horizon), ``twilight`` (0 .. -6 degrees) or ``night``."""
    if elevation_deg > 0.0:
        return DAY
    if elevation_deg > TWILIGHT_DEG:
        return TWILIGHT
    return NIGHT


def sun_elevation_deg(time: float, latitude_deg: float, utc_offset_h: float = 0.0) -> float:
    """Sun elevation (degrees) at UNIX ``time`` for a place at ``latitude_deg`` whose local solar time is
    UTC + ``utc_offset_h`` (the same simple solar geometry as the synthetic world's sun)."""
    doy = datetime.fromtimestamp(time, tz=timezone.utc).timetuple().tm_yday
    decl = math.radians(23.44) * math.sin(2 * math.pi * (284 + doy) / 365.0)
    hour_angle = math.radians(15.0 * (((time / 3600.0 + utc_offset_h) % 24.0) - 12.0))
    lat = math.radians(latitude_deg)
    up = math.sin(lat) * math.sin(decl) + math.cos(lat) * math.cos(decl) * math.cos(hour_angle)
    return math.degrees(math.asin(max(-1.0, min(1.0, up))))


def condition_at(time: float, latitude_deg: float, utc_offset_h: float = 0.0) -> str:
    """The light condition at UNIX ``time`` at a place on Earth (see ``sun_elevation_deg``)."""
    return condition_of_elevation(sun_elevation_deg(time, latitude_deg, utc_offset_h))


def season_of_month(month: int) -> str:
    """Meteorological season of a month 1-12 (northern hemisphere)."""
    if month not in SEASONS:
        raise ValueError(f"month must be 1-12, got {month}")
    return SEASONS[month]


def season_at(time: float, utc_offset_h: float = 0.0) -> str:
    """The season of UNIX ``time``."""
    return season_of_month((datetime.fromtimestamp(time, tz=timezone.utc) + timedelta(hours=utc_offset_h)).month)


def pair_condition(map_condition: str, query_condition: str) -> str:
    """``"<map>-<query>"``, the pair's condition label."""
    return f"{map_condition}-{query_condition}"


def is_cross(map_condition: str, query_condition: str) -> bool:
    """A pair is cross-condition when its map and query conditions differ."""
    return map_condition != query_condition


class SunConditions:
    """Label by the sun's elevation at the image's time at ``latitude_deg`` (local solar time UTC +
    ``utc_offset_h``): day / twilight / night. For a user's recordings with times but no labels."""

    def __init__(self, latitude_deg: float, utc_offset_h: float = 0.0) -> None:
        self.latitude_deg, self.utc_offset_h = float(latitude_deg), float(utc_offset_h)

    def __call__(self, time: float) -> str:
        return condition_at(time, self.latitude_deg, self.utc_offset_h)


class SeasonConditions:
    """Label by the season of the image's time (the real sets, visited over months)."""

    def __init__(self, utc_offset_h: float = 0.0) -> None:
        self.utc_offset_h = float(utc_offset_h)

    def __call__(self, time: float) -> str:
        return season_at(time, self.utc_offset_h)


def normalise_label(label) -> str:
    """A condition label as the study compares them: lower case, runs of whitespace as one space, no spaces at
    either end (``" Night "``, ``"NIGHT"`` and ``"night"`` are one condition; ``"Late  dusk"`` is ``"late dusk"``)."""
    return " ".join(str(label).split()).lower()


def image_conditions(dataset, rule=None) -> dict[str, str] | None:
    """{image_id: condition} of a ``Dataset``: the loader's own labels (``meta["conditions"]``: the synthetic
    world's sun, a ``condition`` column of a user's times.csv) where it has them, else ``rule(time)`` per image
    (``SunConditions``, ``SeasonConditions``), else None (no labels); every label ``normalise_label``'d, so labels
    that differ only in case or whitespace are one condition."""
    given = dataset.meta.get("conditions")
    if given:
        missing = [r.image_id for r in dataset.records if r.image_id not in given]
        if missing:
            raise ValueError(f"{dataset.name}: no condition for {len(missing)} images, e.g. {missing[0]}")
        return {r.image_id: normalise_label(given[r.image_id]) for r in dataset.records}
    if rule is None:
        return None
    return {r.image_id: normalise_label(rule(r.time)) for r in dataset.records}


def pair_conditions(pairs, conditions: dict[str, str]) -> tuple[list[str], list[str], list[str], list[bool]]:
    """(map conditions, query conditions, pair labels "<map>-<query>", cross flags) of ``pairs``
    (objects with ``map_id`` and ``query_id``)."""
    m = [conditions[p.map_id] for p in pairs]
    q = [conditions[p.query_id] for p in pairs]
    return m, q, [pair_condition(a, b) for a, b in zip(m, q)], [is_cross(a, b) for a, b in zip(m, q)]
