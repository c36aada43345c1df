"""Visual teach and repeat in simulation: does a robot get home with these landmarks?

Teach (``teach``): drive a ``TaughtPath`` once, recording the velocity commands and a map image every
``map_spacing_m``. Repeat (``repeat``): replay the commands by odometric distance with injected odometry error
(``OdometryError``: gyro bias, wheel slip, start offset), correcting the heading from a ``Sensor``'s horizontal
shift between the current view and the map image at the current distance, with the sensor's latency
(``latency``). Measure (``run_metrics``): lateral and heading error along the path, per lap, at the end, and the
corridor. The experiment (``experiment.navigate``: a simulated world's route taught once, repeated under every
condition with every combination), which combinations and latencies (``combinations``), its summary and report
(``report``) and a trained detector for the robot (``detector``, torch) are modules of their own, imported by
name. ``RouteMap`` (``route_map``) is the one teach-time map cache, shared with ``landmarks.realtime``. Everything
is arrays, dataclasses and callables: rendering comes in as a function, nothing is read or written here
(``stages.navigate`` does that).

Sign convention (the project's): shift = x(current) - x(map); positive when the robot is turned left of the
map's heading, so the correction turns it right (``correction_rate``).
"""

from landmarks.navigation.figures import plot_convergence, plot_trajectories
from landmarks.navigation.latency import DelayQueue, next_start
from landmarks.navigation.metrics import RunMetrics, StepErrors, run_metrics, step_errors
from landmarks.navigation.odometry import OdometryError, Slip, arc_step
from landmarks.navigation.path import TaughtPath, wrap_angle
from landmarks.navigation.repeat import RepeatSettings, Trajectory, correction_rate, repeat, start_pose
from landmarks.navigation.route_map import Detector, FrameTiming, RouteMap
from landmarks.navigation.sensors import AlignerSensor, Frame, Measurement, NoCorrection, PerfectSensor, Sensor
from landmarks.navigation.teach import MapFrame, RenderFn, Teach, teach

__all__ = [
    "plot_convergence", "plot_trajectories", "DelayQueue", "next_start", "RunMetrics", "StepErrors", "run_metrics",
    "step_errors", "OdometryError", "Slip", "arc_step", "TaughtPath", "wrap_angle", "RepeatSettings", "Trajectory",
    "correction_rate", "repeat", "start_pose", "AlignerSensor", "Frame", "Measurement", "NoCorrection",
    "PerfectSensor", "Sensor", "MapFrame", "RenderFn", "Teach", "teach", "Detector", "FrameTiming", "RouteMap",
]
