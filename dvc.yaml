# The pipeline. Values come from conf/ (Hydra): each stage lists the config files it reads as `params`, so a change
# to one file re-runs exactly the stages that read it. The sweep (datasets, methods, aligners) and the results
# layout come from conf/pipeline.yaml, the same file the stages read: no path or value is written twice.
vars:
  - conf/pipeline.yaml
  - conf/config.yaml:weights_file

stages:
  rectify:
    foreach: ${datasets}
    do:
      cmd: python -m stages.rectify dataset=${item}
      deps:
        - src/landmarks/data
        - stages/rectify.py
        - stages/rectified.py
        - stages/common.py
      params:
        - conf/dataset/${item}.yaml:
            - name
            - loader
            - split
            - conditions
            - calibration
        - conf/rectify.yaml:
        - conf/config.yaml:
            - n_jobs
      outs:
        - ${results}/${item}/${layout.rectified}

  align_baseline:
    foreach: ${datasets}
    do:
      cmd: python -m stages.align dataset=${item} +method=${baseline.method} +aligner=${baseline.aligner}
      deps:
        - ${results}/${item}/${layout.rectified}
        - src/landmarks/align
        - stages/align.py
        - src/landmarks/data/imageio.py
        - src/landmarks/data/records.py
        - src/landmarks/detect/detections.py
        - src/landmarks/detect/rle.py
        - stages/combos.py
        - stages/common.py
        - stages/detections_io.py
        - stages/rectified.py
      params:
        - conf/aligner/${baseline.aligner}.yaml:
        - conf/rectify.yaml:
            - reference_width
      outs:
        - ${results}/${item}/${layout.alignment}/${baseline.method}-${baseline.aligner}.csv

  fetch_weights:
    cmd: python -m stages.fetch_weights
    deps:
      - src/landmarks/detect/weights.py
      - stages/fetch_weights.py
      - stages/common.py
    params:
      - conf/config.yaml:
          - weights_file
    outs:
      - ${weights_file}

  generate_masks:
    matrix:
      dataset: ${datasets}
      method: ${methods}
    cmd: python -m stages.generate_masks dataset=${item.dataset} +method=${item.method}
    deps:
      - ${results}/${item.dataset}/${layout.rectified}
      - src/landmarks/masks
      - stages/generate_masks.py
      - src/landmarks/data/imageio.py
      - src/landmarks/data/records.py
      - src/landmarks/data/split.py
      - stages/combos.py
      - stages/common.py
      - stages/rectified.py
    params:
      - conf/method/${item.method}.yaml:
      # Pulled in by the method files (the refinement of every method; autodidact64 inherits autodidact32).
      - conf/method/refine/default.yaml:
      - conf/method/autodidact32.yaml:
      - conf/dataset/${item.dataset}.yaml:
          - method_overrides
          - max_train_images
      - conf/config.yaml:
          - seed
    outs:
      - ${results}/${item.dataset}/${layout.masks}/${item.method}

  # Training seeds (pipeline.yaml `seeds`) multiply train -> infer -> align; the masks and the world stay fixed.
  train:
    matrix:
      dataset: ${datasets}
      method: ${methods}
      seed: ${seeds}
    cmd: python -m stages.train dataset=${item.dataset} +method=${item.method} seed=${item.seed}
    deps:
      - ${results}/${item.dataset}/${layout.rectified}
      - ${results}/${item.dataset}/${layout.masks}/${item.method}
      - ${weights_file}
      - src/landmarks/detect
      - stages/train.py
      - src/landmarks/data/records.py
      - src/landmarks/data/imageio.py
      - src/landmarks/masks/coco.py
      - src/landmarks/masks/rle.py
      - stages/combos.py
      - stages/common.py
      - stages/rectified.py
    params:
      - conf/train.yaml:
      - conf/model/mobilenet.yaml:
      - conf/model/resnet50.yaml:
      - conf/config.yaml:
          - defaults
    outs:
      - ${results}/${item.dataset}/${layout.seeds}/${item.seed}/${layout.models}/${item.method}
    plots:
      - ${results}/${item.dataset}/${layout.seeds}/${item.seed}/${layout.training}/${item.method}:
          cache: false
          x: step

  # Mask quality (synthetic: precision/recall against the world's labels) and validation mAP, one metrics file.
  collect_metrics:
    foreach: ${datasets}
    do:
      cmd: python -m stages.collect_metrics dataset=${item}
      deps:
        - ${results}/${item}/${layout.masks}
        - ${results}/${item}/${layout.seeds}
        - stages/collect_metrics.py
        - stages/combos.py
        - stages/common.py
      metrics:
        - ${results}/${item}/${layout.method_metrics}:
            cache: false

  infer:
    matrix:
      dataset: ${datasets}
      method: ${methods}
      seed: ${seeds}
    cmd: python -m stages.infer dataset=${item.dataset} +method=${item.method} seed=${item.seed}
    deps:
      - ${results}/${item.dataset}/${layout.rectified}
      - ${results}/${item.dataset}/${layout.seeds}/${item.seed}/${layout.models}/${item.method}
      - src/landmarks/detect
      - stages/infer.py
      - src/landmarks/data/imageio.py
      - src/landmarks/data/records.py
      - src/landmarks/evaluate/gallery.py
      - src/landmarks/masks/coco.py
      - src/landmarks/masks/rle.py
      - stages/combos.py
      - stages/common.py
      - stages/rectified.py
      - stages/train.py
    params:
      - conf/infer.yaml:
      - conf/model/mobilenet.yaml:
      - conf/model/resnet50.yaml:
      - conf/config.yaml:
          - defaults
    outs:
      - ${results}/${item.dataset}/${layout.seeds}/${item.seed}/${layout.detections}/${item.method}

  align:
    matrix:
      dataset: ${datasets}
      method: ${methods}
      aligner: ${aligners}
      seed: ${seeds}
    cmd: python -m stages.align dataset=${item.dataset} +method=${item.method} +aligner=${item.aligner} seed=${item.seed}
    deps:
      - ${results}/${item.dataset}/${layout.rectified}
      - ${results}/${item.dataset}/${layout.seeds}/${item.seed}/${layout.detections}/${item.method}
      - src/landmarks/align
      - stages/align.py
      - src/landmarks/data/imageio.py
      - src/landmarks/data/records.py
      - src/landmarks/detect/detections.py
      - src/landmarks/detect/rle.py
      - stages/combos.py
      - stages/common.py
      - stages/detections_io.py
      - stages/rectified.py
    params:
      - conf/aligner/${item.aligner}.yaml:
      # sift_masked inherits the baseline's SIFT settings (conf/aligner/sift_masked.yaml); DVC cannot make a
      # dependency conditional on the matrix item, so every align stage tracks them.
      - conf/aligner/${baseline.aligner}.yaml:
      - conf/rectify.yaml:
          - reference_width
    outs:
      - ${results}/${item.dataset}/${layout.seeds}/${item.seed}/${layout.alignment}/${item.method}-${item.aligner}.csv

  align_extra:
    matrix:
      dataset: ${datasets}
      method: ${methods}
      aligner: ${extra_aligners}
      seed: ${seeds}
    cmd: python -m stages.align dataset=${item.dataset} +method=${item.method} +aligner=${item.aligner} seed=${item.seed}
    deps:
      - ${results}/${item.dataset}/${layout.rectified}
      - ${results}/${item.dataset}/${layout.seeds}/${item.seed}/${layout.detections}/${item.method}
      - src/landmarks/align
      - stages/align.py
      - src/landmarks/data/imageio.py
      - src/landmarks/data/records.py
      - src/landmarks/detect/detections.py
      - src/landmarks/detect/rle.py
      - stages/combos.py
      - stages/common.py
      - stages/detections_io.py
      - stages/rectified.py
      # fused composes other aligners' files (its coarse aligner, the SIFT baseline): track them all.
      - conf/aligner
    params:
      - conf/aligner/${item.aligner}.yaml:
      - conf/rectify.yaml:
          - reference_width
    outs:
      - ${results}/${item.dataset}/${layout.seeds}/${item.seed}/${layout.alignment}/${item.method}-${item.aligner}.csv

  score:
    foreach: ${datasets}
    do:
      cmd: python -m stages.score dataset=${item}
      deps:
        - ${results}/${item}/${layout.rectified}
        - ${results}/${item}/${layout.alignment}
        - ${results}/${item}/${layout.seeds}
        - src/landmarks/evaluate
        - stages/score.py
        - stages/alignments.py
        - src/landmarks/data/records.py
        - src/landmarks/data/imageio.py
        - src/landmarks/data/rectify.py
        - src/landmarks/data/split.py
        - stages/combos.py
        - stages/common.py
        - stages/rectified.py
      params:
        - conf/score.yaml:
        - conf/pipeline.yaml:
            - seeds
      metrics:
        - ${results}/${item}/${layout.scores}:
            cache: false
      plots:
        - ${results}/${item}/cdf.csv:
            cache: false
            template: cdf_by_combination
            x: error_px
            y: cdf
            title: Error CDF per combination

  report:
    foreach: ${datasets}
    do:
      cmd: python -m stages.report dataset=${item}
      deps:
        - ${results}/${item}/${layout.scores}
        - ${results}/${item}/${layout.alignment}
        - ${results}/${item}/${layout.masks}
        - ${results}/${item}/${layout.seeds}
        - ${results}/${item}/${layout.rectified}
        - src/landmarks/evaluate
        - stages/report.py
        - stages/runinfo.py
        - stages/report_failures.py
        - stages/detections_io.py
        - src/landmarks/data/imageio.py
        - src/landmarks/detect/detections.py
        - src/landmarks/detect/rle.py
        - src/landmarks/data/records.py
        - stages/common.py
        - stages/rectified.py
        - stages/alignments.py
        - stages/combos.py
        - stages/report_masks.py
        - stages/html_report.py
        - stages/summary.py
      params:
        - conf/score.yaml:
        - conf/report.yaml:
        - conf/pipeline.yaml:
            - seeds
      outs:
        - ${results}/${item}/${layout.report}
        - ${results}/${item}/report.html
        - ${results}/${item}/stats.json
        - ${results}/${item}/${layout.figures}

  # Teach and repeat in simulation: only the synthetic dataset has a world to drive in. The combinations come from
  # the report's stats.json and scores.json (representatives, best-fused), so the report cannot depend on this
  # stage in turn: its navigation section shows the last navigate run.
  navigate:
    cmd: python -m stages.navigate dataset=synthetic
    deps:
      - ${results}/synthetic/${layout.seeds}
      - ${results}/synthetic/stats.json
      - ${results}/synthetic/${layout.scores}
      - src/landmarks/data/synthetic
      - src/landmarks/navigation
      - src/landmarks/align
      - src/landmarks/detect
      - stages/navigate.py
      - stages/runinfo.py
      - src/landmarks/data/conditions.py
      - stages/html_report.py
      - src/landmarks/data/imageio.py
      - src/landmarks/data/records.py
      - src/landmarks/data/rectify.py
      - src/landmarks/evaluate/errors.py
      - src/landmarks/evaluate/tables.py
      - stages/align.py
      - stages/combos.py
      - stages/common.py
      - stages/detections_io.py
      - stages/rectified.py
      # the representatives' aligners are known only at run time (and fused composes others): track them all
      - conf/aligner
    params:
      - conf/navigate.yaml:
      - conf/aligner/${baseline.aligner}.yaml:
      - conf/dataset/synthetic.yaml:
          - loader
      - conf/infer.yaml:
      - conf/model/mobilenet.yaml:
      - conf/rectify.yaml:
          - pyramid_levels
          - reference_width
      - conf/config.yaml:
          - seed
    outs:
      - ${results}/synthetic/navigation
