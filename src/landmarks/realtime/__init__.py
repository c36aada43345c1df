"""The robot's runtime: what a teach-and-repeat robot runs per camera frame, made fast on a CPU.

- :class:`SpeedProfile` / :func:`apply_profile`: inference-time levers on a trained Mask R-CNN (fewer RPN
  proposals, fewer detections, int8 dynamic quantisation of the box head's linear layers) that change no weight
  the detector learned; whether accuracy holds is measured, not assumed (``benchmarks/bench_realtime.py``).
- :class:`TeachMap`: detections of the map images computed once, at teach time, so a frame costs one network run
  (the query image) plus matching.
"""

from landmarks.realtime.profile import FastDetector, SpeedProfile, apply_profile
from landmarks.realtime.teach_map import TeachMap

__all__ = ["FastDetector", "SpeedProfile", "TeachMap", "apply_profile"]
