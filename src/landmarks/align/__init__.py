"""Aligners: turn two images (and their landmark detections) into the horizontal shift gt = x(query) - x(map)."""

from landmarks.align.base import Aligner, Alignment

__all__ = ["Aligner", "Alignment"]
