"""Photometric training augmentation: the changes of light and camera a landmark detector must survive.

A repeat at night or in another season sees the same places darker or brighter, with another tone curve, another
white balance, more sensor noise and more blur (long exposures while moving). ``augment`` imitates each of these on
one training sample, every effect applied with its own probability and strength drawn from its range:

1. blur (optics / focus): a Gaussian of sigma drawn from ``blur_sigma`` px;
2. motion blur (a long exposure while driving): a horizontal box kernel of ``motion_blur_length`` px;
3. exposure: a gain drawn log-uniformly from ``exposure_gain`` (0.25: two stops darker);
4. colour temperature: red x exp(t), blue x exp(-t), t uniform in ``temperature`` (t > 0 warmer, sodium street
   light; t < 0 bluer, dusk and snow);
5. sensor noise: shot noise (signal dependent, standard deviation ``s * sqrt(x)`` for intensity x in [0, 1], s
   uniform in ``shot_noise``) plus read noise (standard deviation uniform in ``read_noise``), then clipping;
6. gamma: x ** g, g drawn log-uniformly from ``gamma`` (g > 1 darkens the mid-tones);
7. an optional horizontal flip (``flip_p``), the only geometric effect: it flips the masks with the image.

The photometric effects (1-6) never move a pixel, so the masks stay as they are. Every random number comes from
the ``rng`` passed in, so one generator state gives one output; the scalars (whether each effect applies, and its
strength) are all drawn first, in a fixed order, so a change of one probability does not reshuffle the others.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import cv2
import numpy as np

Range = tuple[float, float]


@dataclass(frozen=True)
class PhotometricAugmentation:
    """Ranges (lo, hi) and probabilities of ``augment``'s effects (see the module docstring); conf/train.yaml's
    ``augment`` block sets them all."""

    exposure_p: float
    exposure_gain: Range
    gamma_p: float
    gamma: Range
    temperature_p: float
    temperature: Range
    blur_p: float
    blur_sigma: Range
    motion_blur_p: float
    motion_blur_length: tuple[int, int]
    noise_p: float
    shot_noise: Range
    read_noise: Range
    flip_p: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("_p"):
                if not 0.0 <= value <= 1.0:
                    raise ValueError(f"augment.{f.name} must be a probability in [0, 1], got {value}")
            elif len(value) != 2 or value[0] > value[1]:
                raise ValueError(f"augment.{f.name} must be a range [lo, hi] with lo <= hi, got {value}")
        positive = ("exposure_gain", "gamma", "motion_blur_length")
        for name in positive:
            if getattr(self, name)[0] <= 0:
                raise ValueError(f"augment.{name} must be positive, got {getattr(self, name)}")
        for name in ("blur_sigma", "shot_noise", "read_noise"):
            if getattr(self, name)[0] < 0:
                raise ValueError(f"augment.{name} must be non-negative, got {getattr(self, name)}")

    @classmethod
    def of(cls, block: Mapping) -> PhotometricAugmentation | None:
        """From conf/train.yaml's ``augment`` block (lists as ranges); None when ``enabled`` is false."""
        if not block["enabled"]:
            return None
        values = {f.name: block[f.name] for f in fields(cls)}
        return cls(**{k: v if k.endswith("_p") else tuple(v) for k, v in values.items()})


def _log_uniform(rng: np.random.Generator, lo_hi: Range) -> float:
    lo, hi = lo_hi
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def augment(image: np.ndarray, masks: np.ndarray, params: PhotometricAugmentation,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """One augmented copy of a sample: ``image`` H x W x 3 uint8 RGB, ``masks`` (N, H, W) bool.

    Returns a new (image, masks), uint8 and bool of the same shapes; the inputs are not modified. The masks are
    returned unchanged (a copy) unless the flip applies, which mirrors image and masks left-right together.
    Deterministic: the same ``rng`` state gives the same output.
    """
    image, masks = np.asarray(image), np.asarray(masks, dtype=bool)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image must be H x W x 3 uint8, got {image.shape} {image.dtype}")
    if masks.ndim != 3 or masks.shape[1:] != image.shape[:2]:
        raise ValueError(f"masks of shape {masks.shape} do not match an image of shape {image.shape}")
    p = params
    # All scalar draws first, in a fixed order (see the module docstring).
    apply = {name: rng.random() < getattr(p, f"{name}_p")
             for name in ("blur", "motion_blur", "exposure", "temperature", "noise", "gamma", "flip")}
    sigma = rng.uniform(*p.blur_sigma)
    length = int(rng.integers(p.motion_blur_length[0], p.motion_blur_length[1] + 1))
    gain = _log_uniform(rng, p.exposure_gain)
    t = rng.uniform(*p.temperature)
    shot, read = rng.uniform(*p.shot_noise), rng.uniform(*p.read_noise)
    g = _log_uniform(rng, p.gamma)

    x = image.astype(np.float32) / 255.0
    if apply["blur"] and sigma > 0:
        x = cv2.GaussianBlur(x, (0, 0), sigmaX=sigma, borderType=cv2.BORDER_REFLECT)
    if apply["motion_blur"] and length > 1:
        kernel = np.full((1, length), 1.0 / length, np.float32)
        x = cv2.filter2D(x, -1, kernel, borderType=cv2.BORDER_REFLECT)
    if apply["exposure"]:
        x = x * gain
    if apply["temperature"]:
        x = x * np.array([np.exp(t), 1.0, np.exp(-t)], np.float32)
    if apply["noise"]:
        std = np.sqrt(shot**2 * np.clip(x, 0.0, None) + read**2)
        x = x + std * rng.standard_normal(x.shape).astype(np.float32)
    x = np.clip(x, 0.0, 1.0)
    if apply["gamma"]:
        x = x**g
    out = np.round(x * 255.0).astype(np.uint8)
    if apply["flip"]:
        return np.ascontiguousarray(out[:, ::-1]), np.ascontiguousarray(masks[:, :, ::-1])
    return out, masks.copy()
