pipeline:
  results: results
  datasets:
  - synthetic
  seeds:
  - 0
  layout:
    seeds: seeds
    training: training
    rectified: rectified
    rectified_meta: meta.json
    masks: masks
    models: models
    detections: detections
    alignment: alignment
    timing: timing
    timings: timings.json
    timing_report: timing.md
    figures: figures
    scores: scores.json
    cdf: cdf.csv
    stats: stats.json
    report: report.md
    report_html: report.html
    navigation: navigation
    navigation_plan: navigation_plan.json
    navigation_drives: navigation_drives
    code: code
    studies: studies
    summary: summary.md
    method_metrics: method_metrics.json
    detector_digest: detectors.json
    metrics: metrics.json
    gallery: gallery.png
    tables: tables
    pooled: pooled
    fold: fold{index}
  methods:
  - autodidact32
  - autodidact64
  - optflow
  - persistent
  - temporal
  aligners:
  - template
  - conv
  - conv_colour
  - sift_masked
  - position
  - mean_colour
  - colour_hist
  extra_aligners:
  - fused
  - masked_aliked
  - steered
  - steered_aliked
  method_aligners:
  - template
  - conv
  - conv_colour
  - sift_masked
  - position
  - mean_colour
  - colour_hist
  - fused
  - masked_aliked
  - steered
  - steered_aliked
  baselines:
  - aliked
  - aliked_lightglue
  - disk_lightglue
  - sift
  - xfeat
  baseline:
    method: none
    aligner: aliked
rectify:
  width: 640
  height: null
  pyramid_levels: 1
  reference_width: 320
model:
  name: mobilenet
  builder:
    _target_: landmarks.detect.model.build_model
    backbone: mobilenet_v2_fpn
    num_classes: 2
    min_size: 160
    max_size: 320
  weights: weights/mobilenet_v2-b0353104.pth
train:
  epochs: 4
  batch_size: 2
  lr: 0.005
  warmup_iters: 50
  lr_schedule: step
  early_stop_patience: 0
  early_stop_metric: segm_map
  augment:
    enabled: false
    exposure_p: 0.8
    exposure_gain:
    - 0.125
    - 2.0
    gamma_p: 0.5
    gamma:
    - 0.67
    - 1.5
    temperature_p: 0.5
    temperature:
    - -0.3
    - 0.3
    blur_p: 0.3
    blur_sigma:
    - 0.3
    - 1.5
    motion_blur_p: 0.2
    motion_blur_length:
    - 3
    - 9
    noise_p: 0.5
    shot_noise:
    - 0.0
    - 0.05
    read_noise:
    - 0.0
    - 0.03
    flip_p: 0.5
  grad_clip_norm: 200.0
  spike_factor: 10.0
  spike_window: 20
  max_skipped_steps: 5
  val_fraction: 0.1
  start: imagenet
  pooled_sources:
  - synthetic
  - planetarium
  - stromovka
  skip_empty: false
  device: auto
  threads: 2
  precision: auto
  channels_last: true
  checkpoints: .checkpoints
infer:
  min_score: 0.5
  max_area_fraction: 0.3333333333
  mask_threshold: 0.5
  threads: 2
  precision: auto
score:
  failure_px: 70.0
  reference_width: 320
  cdf_max_px: 150.0
  cdf_step_px: 1.0
  tie_tolerance: 0.0
  alpha: 0.05
  reference:
    name: none-constant
    shift_px: 0.0
  permutations: 1999
  bootstrap:
    resamples: 2000
    level: 0.95
    seed: 0
report:
  viewer:
    largest: 4
    typical: 4
    seed: 0
navigate:
  teach_time: '2022-04-30T10:00:00Z'
  speed_mps: 1.0
  map_spacing_m: 1.0
  path:
    start_m: 0.0
    length_m: null
  conditions:
  - name: afternoon
    time: '2022-04-30T14:00:00Z'
    laps: 3
  - name: night
    time: '2022-04-30T22:00:00Z'
    laps: 1
  - name: dawn
    time: '2022-05-01T04:30:00Z'
    laps: 1
    teach: '2022-04-30T22:00:00Z'
  repeat:
    dt_s: 0.05
    camera_hz: 0.5
    gain: 0.5
    latency_s: fixed
    along_search: 0
    along_gain: 0.5
    abort_m: 3.0
  latencies:
    sift: 0.08
    landmark: 0.16
    none-xfeat: 0.016
    none-aliked: 0.094
    none-aliked_lightglue: 0.62
    none-disk_lightglue: 0.9
  odometry:
    gyro_bias_rad_s: 0.005
    slip_std: 0.05
    slip_tau_s: 2.0
    slip_bias_v: 0.0
    lateral_offset_m: 0.5
    heading_offset_deg: 5.0
  corridor_m: 1.0
  perfect_depth_m: 13.0
  render: pyramid
  fold: 0
  combinations:
  - perfect
  - none
  - none-sift
  - representatives
  - best-fused
teach:
  traversal: null
  fold: 0
  place_spacing_m: 1.0
  out: null
studies:
  ceiling:
    name: ceiling
    aligners:
    - steered
    - steered_aliked
    - sift_masked
    - fused
    min_area_fraction: 0.001
    max_area_fraction: 0.3333333333
    references:
    - aliked
    - sift
  versus_baseline:
    name: versus_baseline
    against:
    - aliked
    - sift
    extra_combinations: []
    failure_px: 70.0
    reference_width: 320
    cdf_max_px: 70.0
    alpha: 0.05
    alternative: two-sided
    bootstrap:
      resamples: 2000
      level: 0.95
      seed: 0
    figure_best: 6
  detector_crossval:
    name: detector_crossval
    max_images_per_fold: 60
    min_score: 0.5
    mask_threshold: 0.5
    precision: auto
    threads: 2
  detector_labels:
    name: detector_labels
    max_area_fraction: 0.3333333333
    max_mask_images: 200
  baseline_by_hour:
    name: baseline_by_hour
    aligners:
    - sift
    - sift_study
    every: 1
    failure_px: 70.0
    reference_width: 320
results_page:
  markdown: docs/results.md
  facts: docs/results.json
  readme: README.md
seed: 0
n_jobs: 2
weights_file: weights/mobilenet_v2-b0353104.pth
feature_weights:
  xfeat: weights/xfeat-0f5187fd.pt
  xfeat_lighterglue: weights/xfeat_lighterglue-766102df.pt
  aliked_n16: weights/aliked_n16-5be87048.pth
  aliked_lightglue: weights/aliked_lightglue-d975e965.pth
  disk_depth: weights/disk_depth-9c2ee4de.pth
  disk_lightglue: weights/disk_lightglue-b5b21d47.pth
datasets:
  planetarium:
    name: planetarium
    loader:
      _target_: landmarks.data.loaders.load_visits_table
      root: ../shared/data/planetarium
      name: planetarium
      image_pattern: images/{visit:02d}{place:02d}.png
      shifts_file: ground_truth/angles.txt
      start_time: 1252368000.0
      interval_s: 2592000.0
    split:
      _target_: landmarks.data.split.PlaceFolds
      n_folds: 2
    conditions:
      _target_: landmarks.data.conditions.SeasonConditions
    calibration: null
    max_train_images: null
    method_overrides:
      temporal:
        reference: null
        longest_period: 31104000
        shortest_period: 5184000
        period_min: 5184000
        period_max: 15552000
  stromovka:
    name: stromovka
    loader:
      _target_: landmarks.data.loaders.load_seasons
      root: ../shared/data/stromovka
      name: stromovka
      season_glob: season_*
      displacements_file: displacements.txt
      reference_season: 0
      start_time: 1404172800.0
      interval_s: 15724800.0
    split:
      _target_: landmarks.data.split.PlaceFolds
      n_folds: 2
    conditions:
      _target_: landmarks.data.conditions.SeasonConditions
    calibration: null
    max_train_images: 60
    method_overrides:
      temporal:
        reference: null
        min_visibility: 0.5
        longest_period: 31449600
        shortest_period: 15724800
        period_min: 0
        period_max: 1000000000000.0
  synthetic:
    name: synthetic
    loader:
      _target_: landmarks.data.synthetic.synthetic_dataset
      name: synthetic
      seed: 0
      n_places: 60
      n_traversals: 27
      start_time: 1651291200.0
      interval_s: 7200.0
      width: 640
      height: 320
      hfov_deg: 70.0
      heading_std_deg: 5.0
      lateral_std_m: 0.25
      along_std_m: 0.15
      closed: true
      map_traversal: 0
    split:
      _target_: landmarks.data.split.TemporalCut
      n_eval_traversals: 8
    conditions: null
    calibration: null
    max_train_images: 160
    method_overrides: {}
  synthetic_tiny:
    name: synthetic_tiny
    loader:
      _target_: landmarks.data.synthetic.synthetic_dataset
      name: synthetic_tiny
      seed: 0
      n_places: 6
      n_traversals: 5
      start_time: 1651291200.0
      interval_s: 7200.0
      width: 320
      height: 160
      hfov_deg: 70.0
      heading_std_deg: 5.0
      lateral_std_m: 0.25
      along_std_m: 0.15
      closed: true
      map_traversal: 0
    split:
      _target_: landmarks.data.split.TemporalCut
      n_eval_traversals: 1
    conditions: null
    calibration: null
    max_train_images: 10
    method_overrides: {}
methods:
  autodidact32:
    impl:
      refine:
        _target_: landmarks.masks.refine.Refinement
        radius: 6.4
        min_area: 1500
        max_area_fraction: null
        grabcut_iterations: 3
        grabcut_band: 10
        seed: 0
      _target_: landmarks.masks.autodidact.AutodidactMasks
      colours: 32
      partners: 2
      pairing: nearest
      keep_top: 0.5
      clip_percent: 1.0
      blur_sigma: 1.0
      min_threshold: 50
      max_threshold: 250
      threshold_step: 10
      min_repeatability: 2
      min_dist_between_blobs: 3
      min_inertia_ratio: 0.05
      blob_color: 255
      dedup_iou: 0.8
      seed: 0
    name: autodidact32
    role: study
    label: A32
  autodidact64:
    impl:
      refine:
        _target_: landmarks.masks.refine.Refinement
        radius: 6.4
        min_area: 1500
        max_area_fraction: null
        grabcut_iterations: 3
        grabcut_band: 10
        seed: 0
      _target_: landmarks.masks.autodidact.AutodidactMasks
      colours: 64
      partners: 2
      pairing: nearest
      keep_top: 0.5
      clip_percent: 1.0
      blur_sigma: 1.0
      min_threshold: 50
      max_threshold: 250
      threshold_step: 10
      min_repeatability: 2
      min_dist_between_blobs: 3
      min_inertia_ratio: 0.05
      blob_color: 255
      dedup_iou: 0.8
      seed: 0
    name: autodidact64
    role: study
    label: A64
  none:
    name: none
    role: baseline
    label: none
    impl: null
  optflow:
    impl:
      refine:
        _target_: landmarks.masks.refine.Refinement
        radius: 0
        min_area: 1500
        max_area_fraction: null
        grabcut_iterations: 3
        grabcut_band: 10
        seed: 0
      _target_: landmarks.masks.optflow.OptFlowMasks
      pyr_scale: 0.5
      levels: 6
      winsize: 20
      iterations: 5
      poly_n: 7
      poly_sigma: 1.7
      quant_levels: 10
      direction_range: full
      keep_top: 0.5
    name: optflow
    role: study
    label: OF
  persistent:
    features:
      name: sift
      role: baseline
      label: SIFT
      impl:
        _target_: landmarks.align.sift.SiftAligner
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
        keypoints_per_kpx: 0.0
        contrast_threshold: 0.0
        edge_threshold: 10.0
        sigma: 1.6
        n_octave_layers: 5
        upsample: 1.0
        clahe_clip: 0.0
        root_sift: true
    name: persistent
    role: study
    label: PL
    impl:
      _target_: landmarks.masks.persistent.PersistentMasks
      matcher:
        _target_: landmarks.align.sift.SiftAligner
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
        keypoints_per_kpx: 0.0
        contrast_threshold: 0.0
        edge_threshold: 10.0
        sigma: 1.6
        n_octave_layers: 5
        upsample: 1.0
        clahe_clip: 0.0
        root_sift: true
      feature_width: 320
      keep_top: 0.5
      inlier_px: 12.0
      min_pair_votes: 8
      min_refound: 0.5
      min_conditions: 2
      superpixel_size: 24.0
      superpixel_ruler: 10.0
      min_seeds: 1
      colour_tolerance: 20.0
      grow_steps: 3
      min_area: 600
      grabcut_iterations: 3
      grabcut_band: 10
      seed: 0
  temporal:
    impl:
      refine:
        _target_: landmarks.masks.refine.Refinement
        radius: 6
        min_area: 1500
        max_area_fraction: null
        grabcut_iterations: 3
        grabcut_band: 10
        seed: 0
      _target_: landmarks.masks.temporal.TemporalMasks
      detector: sift
      n_features: 1500
      ratio: 0.8
      max_dy: 10
      reference: 4
      min_visibility: 0.1
      longest_period: 86400
      shortest_period: 3600
      order: 2
      period_min: 12600
      period_max: 43200
      square: 40
      keep_top: 1.0
    name: temporal
    role: study
    label: TM
aligners:
  aliked:
    name: aliked
    role: baseline
    strongest: true
    label: ALIKED
    impl:
      _target_: landmarks.align.local_features.LocalFeatureAligner
      backend:
        _target_: landmarks.align.features.aliked.AlikedBackend
        weights: weights/aliked_n16-5be87048.pth
        max_keypoints: 2048
        detection_threshold: 0.2
        nms_radius: 2
        threads: 1
        channels_last: true
      matcher: mutual
      ratio: 0.8
      max_dy_px: 30.0
      vertical: guided
      bin_px: 1.0
      window_px: 12.0
      min_votes: 1
      reference_width: 320
  aliked_lightglue:
    fine:
      name: aliked
      role: baseline
      strongest: true
      label: ALIKED
      impl:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.aliked.AlikedBackend
          weights: weights/aliked_n16-5be87048.pth
          max_keypoints: 2048
          detection_threshold: 0.2
          nms_radius: 2
          threads: 1
          channels_last: true
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
    name: aliked_lightglue
    role: baseline
    label: ALIKED+LG
    impl:
      _target_: landmarks.align.glued_features.GluedFeatureAligner
      backend:
        _target_: landmarks.align.features.aliked.AlikedBackend
        weights: weights/aliked_n16-5be87048.pth
        max_keypoints: 2048
        detection_threshold: 0.2
        nms_radius: 2
        threads: 1
        channels_last: true
      glue:
        _target_: landmarks.align.features.lightglue.LightGlueMatcher
        weights: weights/aliked_lightglue-d975e965.pth
        features: aliked
        filter_threshold: 0.1
        depth_confidence: 0.95
        width_confidence: 0.99
        threads: 1
      max_dy_px: 30.0
      bin_px: 1.0
      window_px: 12.0
      min_votes: 1
      reference_width: 320
  colour_hist:
    name: colour_hist
    role: study
    column: 7
    label: CH
    impl:
      _target_: landmarks.align.colour_hist.ColourHistAligner
      bins: 50
      distance: l2
      matcher: mutual
      ratio: 0.8
      max_dy_px: 30.0
      reference_width: 320
  conv:
    name: conv
    role: study
    column: 2
    label: S
    impl:
      _target_: landmarks.align.conv.ConvAligner
      max_shift_px: 160.0
      reference_width: 320
  conv_colour:
    name: conv_colour
    role: study
    column: 3
    label: SC
    impl:
      _target_: landmarks.align.conv_colour.ConvColourAligner
      max_shift_px: 160.0
      min_overlap: 0.25
      reference_width: 320
  disk_lightglue:
    name: disk_lightglue
    role: baseline
    label: DISK+LG
    impl:
      _target_: landmarks.align.glued_features.GluedFeatureAligner
      backend:
        _target_: landmarks.align.features.disk.DiskBackend
        weights: weights/disk_depth-9c2ee4de.pth
        max_keypoints: 2048
        window_size: 5
        score_threshold: 0.0
        threads: 1
      glue:
        _target_: landmarks.align.features.lightglue.LightGlueMatcher
        weights: weights/disk_lightglue-b5b21d47.pth
        features: disk
        filter_threshold: 0.1
        depth_confidence: 0.95
        width_confidence: 0.99
        threads: 1
      max_dy_px: 30.0
      bin_px: 1.0
      window_px: 12.0
      min_votes: 1
      reference_width: 320
  fused:
    coarse:
      name: template
      role: study
      column: 1
      label: T
      impl:
        _target_: landmarks.align.template.TemplateAligner
        vertical_slack_px: 30.0
        max_shift_px: 160.0
        min_area_px: 20.0
        reference_width: 320
    fine:
      name: sift
      role: baseline
      label: SIFT
      impl:
        _target_: landmarks.align.sift.SiftAligner
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
        keypoints_per_kpx: 0.0
        contrast_threshold: 0.0
        edge_threshold: 10.0
        sigma: 1.6
        n_octave_layers: 5
        upsample: 1.0
        clahe_clip: 0.0
        root_sift: true
    name: fused
    role: extra
    label: FU
    impl:
      _target_: landmarks.align.fused.FusedAligner
      coarse:
        _target_: landmarks.align.template.TemplateAligner
        vertical_slack_px: 30.0
        max_shift_px: 160.0
        min_area_px: 20.0
        reference_width: 320
      fine:
        _target_: landmarks.align.sift.SiftAligner
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
        keypoints_per_kpx: 0.0
        contrast_threshold: 0.0
        edge_threshold: 10.0
        sigma: 1.6
        n_octave_layers: 5
        upsample: 1.0
        clahe_clip: 0.0
        root_sift: true
      window_px: 20.0
      min_votes: 3
      reference_width: 320
  masked_aliked:
    fine:
      name: aliked
      role: baseline
      strongest: true
      label: ALIKED
      impl:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.aliked.AlikedBackend
          weights: weights/aliked_n16-5be87048.pth
          max_keypoints: 2048
          detection_threshold: 0.2
          nms_radius: 2
          threads: 1
          channels_last: true
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
    name: masked_aliked
    role: extra
    label: F-AL
    impl:
      _target_: landmarks.align.masked_features.MaskedFeatureAligner
      fine:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.aliked.AlikedBackend
          weights: weights/aliked_n16-5be87048.pth
          max_keypoints: 2048
          detection_threshold: 0.2
          nms_radius: 2
          threads: 1
          channels_last: true
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
  masked_xfeat:
    fine:
      name: xfeat
      role: baseline
      label: XFeat
      impl:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.xfeat.XFeatBackend
          weights: weights/xfeat-0f5187fd.pt
          top_k: 4096
          detection_threshold: 0.05
          threads: 1
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
    name: masked_xfeat
    role: manual
    label: F-XF
    impl:
      _target_: landmarks.align.masked_features.MaskedFeatureAligner
      fine:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.xfeat.XFeatBackend
          weights: weights/xfeat-0f5187fd.pt
          top_k: 4096
          detection_threshold: 0.05
          threads: 1
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
  mean_colour:
    name: mean_colour
    role: study
    column: 6
    label: C
    impl:
      _target_: landmarks.align.mean_colour.MeanColourAligner
      matcher: mutual
      ratio: 0.8
      max_dy_px: 30.0
      reference_width: 320
  position:
    name: position
    role: study
    column: 5
    label: P
    impl:
      _target_: landmarks.align.position.PositionAligner
      max_dy_px: 30.0
      reference_width: 320
  sift:
    name: sift
    role: baseline
    label: SIFT
    impl:
      _target_: landmarks.align.sift.SiftAligner
      matcher: mutual
      ratio: 0.8
      max_dy_px: 30.0
      vertical: guided
      bin_px: 1.0
      window_px: 12.0
      min_votes: 1
      reference_width: 320
      keypoints_per_kpx: 0.0
      contrast_threshold: 0.0
      edge_threshold: 10.0
      sigma: 1.6
      n_octave_layers: 5
      upsample: 1.0
      clahe_clip: 0.0
      root_sift: true
  sift_masked:
    name: sift_masked
    role: study
    label: F
    impl:
      _target_: landmarks.align.sift_masked.SiftMaskedAligner
      matcher: mutual
      ratio: 0.8
      max_dy_px: 30.0
      vertical: guided
      bin_px: 1.0
      window_px: 12.0
      min_votes: 1
      reference_width: 320
      keypoints_per_kpx: 0.0
      contrast_threshold: 0.0
      edge_threshold: 10.0
      sigma: 1.6
      n_octave_layers: 5
      upsample: 1.0
      clahe_clip: 0.0
      root_sift: true
    column: 4
  sift_study:
    name: sift_study
    role: manual
    label: SIFT-study
    impl:
      _target_: landmarks.align.sift.SiftAligner
      matcher: ratio
      ratio: 0.8
      max_dy_px: 30.0
      vertical: filter
      bin_px: 1.0
      window_px: 5.0
      min_votes: 1
      reference_width: 320
      keypoints_per_kpx: 0.0
      contrast_threshold: 0.0
      edge_threshold: 10.0
      sigma: 1.6
      n_octave_layers: 3
      upsample: 1.0
      clahe_clip: 0.0
      root_sift: false
  steered:
    fine:
      name: sift
      role: baseline
      label: SIFT
      impl:
        _target_: landmarks.align.sift.SiftAligner
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
        keypoints_per_kpx: 0.0
        contrast_threshold: 0.0
        edge_threshold: 10.0
        sigma: 1.6
        n_octave_layers: 5
        upsample: 1.0
        clahe_clip: 0.0
        root_sift: true
    name: steered
    role: extra
    label: ST
    impl:
      _target_: landmarks.align.steered.SteeredAligner
      fine:
        _target_: landmarks.align.sift.SiftAligner
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
        keypoints_per_kpx: 0.0
        contrast_threshold: 0.0
        edge_threshold: 10.0
        sigma: 1.6
        n_octave_layers: 5
        upsample: 1.0
        clahe_clip: 0.0
        root_sift: true
      landmark_weight: 4.0
      background_weight: 0.5
      min_shared: 2
  steered_aliked:
    fine:
      name: aliked
      role: baseline
      strongest: true
      label: ALIKED
      impl:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.aliked.AlikedBackend
          weights: weights/aliked_n16-5be87048.pth
          max_keypoints: 2048
          detection_threshold: 0.2
          nms_radius: 2
          threads: 1
          channels_last: true
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
    name: steered_aliked
    role: extra
    label: ST-AL
    impl:
      _target_: landmarks.align.steered.SteeredAligner
      fine:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.aliked.AlikedBackend
          weights: weights/aliked_n16-5be87048.pth
          max_keypoints: 2048
          detection_threshold: 0.2
          nms_radius: 2
          threads: 1
          channels_last: true
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
      landmark_weight: 4.0
      background_weight: 0.5
      min_shared: 2
  steered_xfeat:
    fine:
      name: xfeat
      role: baseline
      label: XFeat
      impl:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.xfeat.XFeatBackend
          weights: weights/xfeat-0f5187fd.pt
          top_k: 4096
          detection_threshold: 0.05
          threads: 1
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
    name: steered_xfeat
    role: manual
    label: ST-XF
    impl:
      _target_: landmarks.align.steered.SteeredAligner
      fine:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.xfeat.XFeatBackend
          weights: weights/xfeat-0f5187fd.pt
          top_k: 4096
          detection_threshold: 0.05
          threads: 1
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
      landmark_weight: 4.0
      background_weight: 0.5
      min_shared: 2
  template:
    name: template
    role: study
    column: 1
    label: T
    impl:
      _target_: landmarks.align.template.TemplateAligner
      vertical_slack_px: 30.0
      max_shift_px: 160.0
      min_area_px: 20.0
      reference_width: 320
  xfeat:
    name: xfeat
    role: baseline
    label: XFeat
    impl:
      _target_: landmarks.align.local_features.LocalFeatureAligner
      backend:
        _target_: landmarks.align.features.xfeat.XFeatBackend
        weights: weights/xfeat-0f5187fd.pt
        top_k: 4096
        detection_threshold: 0.05
        threads: 1
      matcher: mutual
      ratio: 0.8
      max_dy_px: 30.0
      vertical: guided
      bin_px: 1.0
      window_px: 12.0
      min_votes: 1
      reference_width: 320
  xfeat_lighterglue:
    fine:
      name: xfeat
      role: baseline
      label: XFeat
      impl:
        _target_: landmarks.align.local_features.LocalFeatureAligner
        backend:
          _target_: landmarks.align.features.xfeat.XFeatBackend
          weights: weights/xfeat-0f5187fd.pt
          top_k: 4096
          detection_threshold: 0.05
          threads: 1
        matcher: mutual
        ratio: 0.8
        max_dy_px: 30.0
        vertical: guided
        bin_px: 1.0
        window_px: 12.0
        min_votes: 1
        reference_width: 320
    name: xfeat_lighterglue
    role: manual
    label: XFeat+LG
    impl:
      _target_: landmarks.align.glued_features.GluedFeatureAligner
      backend:
        _target_: landmarks.align.features.xfeat.XFeatBackend
        weights: weights/xfeat-0f5187fd.pt
        top_k: 4096
        detection_threshold: 0.05
        threads: 1
      glue:
        _target_: landmarks.align.features.lightglue.LightGlueMatcher
        weights: weights/xfeat_lighterglue-766102df.pt
        features: xfeat
        filter_threshold: 0.1
        depth_confidence: -1.0
        width_confidence: 0.95
        threads: 1
      max_dy_px: 30.0
      bin_px: 1.0
      window_px: 12.0
      min_votes: 1
      reference_width: 320
