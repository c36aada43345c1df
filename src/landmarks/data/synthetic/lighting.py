"""Lighting as a function of time: sun position, sky colours, ambient level, street lamps, lit windows, gain.

Time is UNIX seconds; the world's local solar time is UTC + ``utc_offset_h`` (default 0). The sun follows the
standard solar-geometry formulas for the world's latitude and the day of the year, so dawn, day, dusk and night
come at plausible hours and the sun's azimuth moves east -> south -> west, shading building faces differently
through the day (and casting shadows that move with it, see world.World.sun_shadow). Colours are linear RGB in
[0, 1] before the camera.

The camera (renderer.finish) is modelled as a camera sees the night: the scene's light level falls about a hundred
times from day to night, auto exposure first lengthens the exposure (up to ``MAX_EXPOSURE_TIME`` times the day's:
motion blur) then raises the sensor gain (up to ``MAX_ISO_GAIN``: photon shot noise and read noise grow with it),
and what it cannot make up stays dark. Street lamps and lit windows are then the brightest things in view.

Weather is drawn per calendar day from the world seed: ``cloudiness`` (0 clear .. 1 overcast) and, on the most
overcast days, rain: ``wetness`` > 0 makes the ground darker and reflective and the air hazier.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timezone

import numpy as np

from landmarks.data.synthetic.texture import hash_unit, smoothstep

# The camera's auto exposure: the scene level it exposes for (a clear day's) and how far it can open up.
DAY_LEVEL = 0.6
MAX_EXPOSURE_TIME = 4.0  # x the day's exposure time (longer: motion blur)
MAX_ISO_GAIN = 8.0  # x the base sensor gain (higher: more noise)
RAIN_CLOUD = 0.6  # days more overcast than this are rainy
MAX_WETNESS = 0.5  # the wettest day: damp ground and a hazier air, never a flood (keeps the weather draw mild)
NIGHT_AMBIENT = 0.0004  # the sky's light on a moonless night (linear, before the camera's gain)

# Fraction of windows lit at night by local hour: busy evenings, a few night owls, an early-morning rise.
_LIT_HOURS = np.array([0.0, 3.0, 5.0, 7.0, 9.0, 17.0, 20.0, 23.0, 24.0])
_LIT_FRACTION = np.array([0.35, 0.12, 0.12, 0.35, 0.15, 0.25, 0.6, 0.45, 0.35])


@dataclass(frozen=True)
class Lighting:
    """Everything the shaders need to know about the light at one moment.

    sun_dir: unit vector (x east, y north, z up) towards the sun (below the horizon at night).
    daylight: 0 at night .. 1 in full day (civil twilight in between).
    sun_rgb / ambient_rgb: direct and diffuse light; zenith_rgb / horizon_rgb: sky colours.
    cloudiness: 0 clear .. 1 overcast (constant for a calendar day, drawn from the world seed).
    lit_fraction: fraction of windows lit; lamp_level: street lamps 0 (off) .. 1 (on).
    gain: the camera's total exposure multiplier (exposure_time x iso_gain); exposure_time: relative to the day's
    (1 .. MAX_EXPOSURE_TIME); iso_gain: sensor gain (1 .. MAX_ISO_GAIN).
    wetness: 0 dry .. 1 a wet (rainy) day.
    night: index of the night (changes at local noon), so each night lights a different set of windows.
    """

    hour: float
    sun_dir: np.ndarray
    daylight: float
    sun_rgb: np.ndarray
    ambient_rgb: np.ndarray
    zenith_rgb: np.ndarray
    horizon_rgb: np.ndarray
    cloudiness: float
    lit_fraction: float
    lamp_level: float
    gain: float
    exposure_time: float
    iso_gain: float
    wetness: float
    night: int


def lighting_at(time: float, seed: int = 0, utc_offset_h: float = 0.0, latitude_deg: float = 50.0) -> Lighting:
    """The lighting of the world with ``seed`` at UNIX time ``time``."""
    local = time + utc_offset_h * 3600.0
    hour = (local / 3600.0) % 24.0
    day = math.floor(local / 86400.0)
    sun = sun_direction(time, utc_offset_h, latitude_deg)
    sin_elev = float(sun[2])

    daylight = float(smoothstep(-0.10, 0.15, sin_elev))  # civil twilight (-6 deg) .. about +9 deg
    twilight = math.exp(-((math.degrees(math.asin(sin_elev)) - 1.0) / 4.0) ** 2)
    cloud = float(hash_unit(seed, day, 0xC10D)) ** 1.5  # clear days more common than overcast ones

    clear_zenith, grey = np.array([0.16, 0.34, 0.78]), np.array([0.55, 0.58, 0.62])
    day_zenith = _mix(clear_zenith, grey * 0.9, cloud)
    day_horizon = _mix(np.array([0.62, 0.74, 0.90]), grey, cloud)
    night_zenith, night_horizon = np.array([0.00015, 0.0002, 0.0004]), np.array([0.0005, 0.00045, 0.00045])
    dusk = np.array([0.95, 0.52, 0.28])

    zenith = _mix(night_zenith, day_zenith, daylight)
    glow = 0.7 * twilight * (1 - cloud)  # an orange band along the horizon at dawn and dusk
    horizon = _mix(_mix(night_horizon, day_horizon, daylight), dusk * (0.25 + 0.6 * daylight), glow)

    sun_strength = float(smoothstep(-0.02, 0.2, sin_elev)) * (1.0 - 0.75 * cloud)
    sun_colour = _mix(np.array([1.0, 0.96, 0.88]), np.array([1.0, 0.62, 0.35]), twilight)
    ambient = (NIGHT_AMBIENT + 0.42 * daylight) * _mix(np.array([0.75, 0.85, 1.0]), np.ones(3), 0.5 + 0.5 * cloud)

    lamp_level = 1.0 - float(smoothstep(-0.06, 0.06, sin_elev))
    lit = float(np.interp(hour, _LIT_HOURS, _LIT_FRACTION))
    sun_rgb = sun_colour * 0.95 * sun_strength
    # Auto exposure for the scene's light level (ambient and some sun; the lamps are local and do not count).
    level = float(np.mean(ambient)) + 0.3 * float(np.mean(sun_rgb))
    gain = float(np.clip(DAY_LEVEL / level, 1.0, MAX_EXPOSURE_TIME * MAX_ISO_GAIN))
    exposure_time = min(gain, MAX_EXPOSURE_TIME)
    wet = MAX_WETNESS * float(smoothstep(RAIN_CLOUD, RAIN_CLOUD + 0.15, cloud))
    return Lighting(
        hour=hour, sun_dir=sun, daylight=daylight, sun_rgb=sun_rgb, ambient_rgb=ambient,
        zenith_rgb=zenith, horizon_rgb=horizon, cloudiness=cloud, lit_fraction=lit, lamp_level=lamp_level,
        gain=gain, exposure_time=exposure_time, iso_gain=gain / exposure_time, wetness=wet,
        night=math.floor(local / 86400.0 - 0.5),
    )


def sun_direction(time: float, utc_offset_h: float = 0.0, latitude_deg: float = 50.0) -> np.ndarray:
    """Unit vector (east, north, up) towards the sun at UNIX ``time``.

    Simple solar geometry: declination from the day of the year, hour angle from local solar time (no equation
    of time), latitude ``latitude_deg``.
    """
    doy = datetime.fromtimestamp(time, tz=timezone.utc).timetuple().tm_yday
    decl = math.radians(23.44) * math.sin(2 * math.pi * (284 + doy) / 365.0)
    hour_angle = math.radians(15.0 * (((time / 3600.0 + utc_offset_h) % 24.0) - 12.0))
    lat = math.radians(latitude_deg)
    east = -math.cos(decl) * math.sin(hour_angle)
    north = math.cos(lat) * math.sin(decl) - math.sin(lat) * math.cos(decl) * math.cos(hour_angle)
    up = math.sin(lat) * math.sin(decl) + math.cos(lat) * math.cos(decl) * math.cos(hour_angle)
    return np.array([east, north, up])


def _mix(a, b, t):
    """Linear interpolation a -> b by t."""
    return np.asarray(a) * (1.0 - t) + np.asarray(b) * t
