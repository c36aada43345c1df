"""The robot's runtime: what a teach-and-repeat robot runs per camera frame, made fast on a CPU.

- :class:`SpeedProfile` / :func:`apply_profile`: inference-time levers on a trained Mask R-CNN (fewer RPN
  proposals, fewer detections, int8 dynamic quantisation of the box head's linear layers) that change no weight
  the detector learned; whether accuracy holds is measured, not assumed (``python -m benchmarks.bench_realtime``).
- ``onnx_export.onnx_accelerated`` (``SpeedProfile(onnx=...)``): the detector's dense layers, or the whole graph,
  in ONNX Runtime: an inference-only export with the same detections (the optional extra ``[onnx]``).
- :class:`RouteMap`: detections of the map images computed once, at teach time, so a frame costs one network run
  (the query image) plus matching.
- :func:`align_in_flight`: several frames in flight, one single-threaded detector each: throughput on 2 cores;
  :func:`repeat_in_flight`: the same for aligners without detections (SIFT), against their teach-time map side.
"""

from landmarks.navigation.route_map import RouteMap  # the one teach-time map, shared with navigation
from landmarks.realtime.in_flight import InFlightRun, align_in_flight, one_thread_per_frame, repeat_in_flight
from landmarks.realtime.profile import FastDetector, SpeedProfile, apply_profile

__all__ = ["FastDetector", "InFlightRun", "SpeedProfile", "RouteMap", "align_in_flight", "apply_profile",
           "one_thread_per_frame", "repeat_in_flight"]
