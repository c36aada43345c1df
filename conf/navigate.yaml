# @package navigate
# Teach and repeat in simulation (landmarks.navigation.experiment): does a robot get home with these landmarks?
# Teach in the synthetic dataset's own world, then repeat under other conditions with odometry error, each
# combination correcting its heading from its own shift measurements (BearNav). Times are UTC (the world's
# solar time is UTC + utc_offset_h, 0 by default).
teach_time: "2022-04-30T10:00:00Z"
speed_mps: 1.0              # teach and repeat speed (the repeat replays the taught commands)
map_spacing_m: 1.0          # a map image every metre, as the dataset's places
path:
  start_m: 0.0
  length_m: null            # null: the whole closed loop, driven `laps` times; e.g. 40: an open path (1 lap)
# Repeats. Budget: the image-based runs cost about (frames x per-frame cost) of wall time, frames =
# laps x 60 m x camera_hz / speed_mps; see landmarks/navigation/experiment.py for the cost model.
conditions:
  - {name: afternoon, time: "2022-04-30T14:00:00Z", laps: 3}     # 4 h after the teach: convergence over laps
  - {name: night, time: "2022-04-30T22:00:00Z", laps: 1}         # street lamps and lit windows only
  # A dawn repeat (sun at -2.3 deg: twilight) of a night teach (22:00, -20 deg): `teach` names the teach run a
  # condition repeats (default: teach_time above); each distinct teach is driven once.
  - {name: dawn, time: "2022-05-01T04:30:00Z", laps: 1, teach: "2022-04-30T22:00:00Z"}
repeat:
  dt_s: 0.05                # control step (the pose integrates exact arcs, so this only quantises timing)
  camera_hz: 0.5            # most measurements per second (a view every 2 m at 1 m/s)
  gain: 0.5                 # 1/s: omega -= gain * shift_px / px_per_rad (stable to ~1.5 s latency at 0.5-5 Hz)
  latency_s: fixed          # fixed: navigate.latencies below (reproducible on any machine); measured: each
                            # measurement's measured compute time (depends on the machine's load); a number: that
                            # for all; scores: each combination's seconds per pair from scores.json
  along_search: 0           # >0: also compare with this many map images each side, correct the distance
  along_gain: 0.5
  abort_m: 3.0              # a run more than this far off the path is lost and stops
# Fixed latencies (seconds from a view to its correction), per combination: an entry by name wins, else `sift` for
# the SIFT-only combinations (none-*) and `landmark` for the others; perfect and none 0. Set once from measured
# runs on 2 idle cores: SIFT with teach-time map features, from bench_realtime's run before the SIFT speed work
# (docs/benchmarks.md; docs/sift_speed.md measures today's default, faster); a landmark combination: the detector
# per frame in bfloat16 plus matching (docs/benchmarks.md, the bench_realtime table).
latencies:
  sift: 0.08
  landmark: 0.16
  # The learned baselines' own (issue 31, docs/features.md: "Frame rate" and "Threads"), a pair with teach-time map
  # features, 1 thread: XFeat; ALIKED (the strongest, driven as the baseline representative) channels-last, idle;
  # the LightGlue ones (driven only when named) from the tuning runs on a loaded machine: upper bounds
  none-xfeat: 0.016
  none-aliked: 0.094
  none-aliked_lightglue: 0.62
  none-disk_lightglue: 0.9
odometry:
  gyro_bias_rad_s: 0.005    # 0.29 deg/s: uncorrected, 0.3 rad of heading error per minute
  slip_std: 0.05            # multiplicative error on v and omega (Gauss-Markov, correlation time slip_tau_s)
  slip_tau_s: 2.0
  slip_bias_v: 0.0          # systematic slip on v (e.g. -0.02: 2 % less ground than the wheels count)
  lateral_offset_m: 0.5     # the repeat starts 0.5 m left of the path's start
  heading_offset_deg: 5.0   # and turned 5 degrees left
corridor_m: 1.0
# The perfect sensor's landmark depth: the median effective depth of SIFT's parallax in this world (a 0.5 m
# lateral offset shifts SIFT's estimate by about 0.5 / 13 rad). .inf: heading-only ground truth (no return to the path).
perfect_depth_m: 13.0
# pyramid: render at the dataset's size and pyrDown to the evaluation size, as the pipeline does; direct: render
# at the evaluation size (4x cheaper to render; SIFT's estimates agree to about 0.5 px, detectors untested).
render: pyramid
fold: 0                     # whose detector: results/<dataset>/models/<method>/fold<fold>.pt
# perfect, none, <method>-<aligner> (e.g. none-sift, optflow-template), and two names expanded from the report:
# representatives (stats.json: one per mask method, plus the baseline) and best-fused (<best mask method>-fused,
# the best by scores.json auc_at_threshold; skipped when there is no mask method).
combinations: [perfect, none, none-sift, representatives, best-fused]
