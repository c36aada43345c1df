# The pipeline. Values come from conf/ (Hydra), once. DVC sees them through params.yaml: the composition of
# conf/study.yaml (conf/config.yaml plus every dataset, mask method and aligner under its own key), written by
# DVC itself on `dvc exp run` (hydra section of .dvc/config) and by `python -m stages.params` after an edit to conf/.
# DVC loads params.yaml as this file's variables (`${pipeline.*}`: the sweep and the results layout) and each stage
# lists the params.yaml keys it reads, so a changed value re-runs exactly the stages that read it, and `dvc params
# diff` / `dvc exp show` compare the whole sweep. The stages themselves compose conf/ at run time; check_params
# (upstream of every stage through params.yaml) stops `dvc repro` with one line when params.yaml is not conf/'s
# composition, so an edit to conf/ never runs under a stale params.yaml.
# Experiments change conf/, the one source: `dvc exp run -S 'conf/aligner/sift.yaml:impl.window_px=8'` edits that
# file in the experiment's workspace, then DVC composes params.yaml from it.

stages:
  # params.yaml is conf/'s composition: this stage only checks it (persist: DVC must not delete it before the run).
  check_params:
    cmd: python -m stages.params --check
    deps:
      - src/landmarks/__init__.py
      - src/landmarks/artifacts
      - src/landmarks/data
      - src/landmarks/detect/__init__.py
      - src/landmarks/detect/settings.py
      - src/landmarks/types
      - stages/__init__.py
      - stages/cli.py
      - stages/params.py
      - stages/roster.py
      # what params.yaml is composed from
      - conf
      - .dvc/config
    outs:
      - params.yaml:
          cache: false
          persist: true

  # The cache's grain is the plug-in: every stage below depends on its own digest file (the sha256 of exactly the
  # project files it runs: its module, what that imports, and the modules its config's _target_s name), not on
  # whole source folders. This stage rewrites them all (in 2 s) when any source or params.yaml changes;
  # a digest whose files did not change keeps its hash, so its stages stay cached (stages/code.py).
  code:
    cmd: python -m stages.code
    deps:
      - src/landmarks
      - stages
      - params.yaml
    outs:
      - ${pipeline.results}/${pipeline.layout.code}:
          cache: false

  rectify:
    foreach: ${pipeline.datasets}
    do:
      cmd: python -m stages.rectify dataset=${item}
      deps:
        - ${pipeline.results}/${pipeline.layout.code}/rectify.json
      params:
        - datasets.${item}.name
        - datasets.${item}.loader
        - datasets.${item}.split
        - datasets.${item}.conditions
        - datasets.${item}.calibration
        - rectify
        - n_jobs
      outs:
        - ${pipeline.results}/${item}/${pipeline.layout.rectified}

  align_baseline:
    # each baseline (pipeline.baselines: the aligners whose role is baseline, the strongest first) with the baseline
    # method, once per dataset: a baseline is not trained, so it has no seed
    matrix:
      dataset: ${pipeline.datasets}
      aligner: ${pipeline.baselines}
    cmd: python -m stages.align dataset=${item.dataset} +method=${pipeline.baseline.method} +aligner=${item.aligner}
    deps:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
      - ${pipeline.results}/${pipeline.layout.code}/align/${item.aligner}.json
      # the learned baselines' weights (fetch_weights runs first; a pinned file never changes, so it re-runs nothing)
      - ${feature_weights.xfeat}
      - ${feature_weights.aliked_n16}
      - ${feature_weights.aliked_lightglue}
      - ${feature_weights.disk_depth}
      - ${feature_weights.disk_lightglue}
    params:
      # an aligner's key holds everything it is built from (composed parts and interpolated values included)
      - aligners.${item.aligner}
      - rectify.reference_width
    outs:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.alignment}/${pipeline.baseline.method}-${item.aligner}.csv
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.timing}/align/${pipeline.baseline.method}-${item.aligner}.csv

  fetch_weights:
    cmd: python -m stages.fetch_weights
    deps:
      - ${pipeline.results}/${pipeline.layout.code}/fetch_weights.json
    params:
      - weights_file
      - feature_weights
    outs:
      - ${weights_file}
      - ${feature_weights.xfeat}
      - ${feature_weights.xfeat_lighterglue}
      - ${feature_weights.aliked_n16}
      - ${feature_weights.aliked_lightglue}
      - ${feature_weights.disk_depth}
      - ${feature_weights.disk_lightglue}

  generate_masks:
    matrix:
      dataset: ${pipeline.datasets}
      method: ${pipeline.methods}
    cmd: python -m stages.generate_masks dataset=${item.dataset} +method=${item.method}
    deps:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
      - ${pipeline.results}/${pipeline.layout.code}/generate_masks/${item.method}.json
    params:
      - methods.${item.method}
      - datasets.${item.dataset}.method_overrides
      - datasets.${item.dataset}.max_train_images
      - seed
    outs:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.masks}/${item.method}
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.timing}/generate_masks/${item.method}.json

  # The pooled start (issue 19, train.start=pooled): one process for every (dataset, method, seed) of the sweep.
  # Its real inputs, the sources' masks, cannot all be listed (the sources, train.pooled_sources, are a list variable,
  # and a fresh machine has only the synthetic set), so it depends on what every dataset's masks are made from: the
  # datasets', rectify and methods' settings and the code digests of rectify and generate_masks (DVC does not hash
  # the raw recordings either: rectify's identity does). It re-runs when any of them changes and decides itself: with
  # start=imagenet (the default) it writes only markers; with start=pooled it retrains a pooled model only when the
  # digest of its sources' mask files and the settings changed. The synthetic world's masks order it after them. Its
  # folder persists (DVC must not delete a pooled model before the check) and each train stage depends on its own
  # subfolder, whose hash changes only when that model is retrained.
  pretrain:
    cmd: python -m stages.pretrain
    deps:
      - ${pipeline.results}/synthetic/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
      - ${pipeline.results}/synthetic/${pipeline.layout.masks}
      - ${weights_file}
      - ${pipeline.results}/${pipeline.layout.code}/pretrain.json
      - ${pipeline.results}/${pipeline.layout.code}/rectify.json
      - ${pipeline.results}/${pipeline.layout.code}/generate_masks
    params:
      - train
      - model
      - datasets
      - rectify
      - methods
      - seed
      - pipeline.datasets
      - pipeline.methods
      - pipeline.seeds
    outs:
      - ${pipeline.results}/${pipeline.layout.pooled}:
          persist: true

  # Training seeds (pipeline.yaml `seeds`) multiply train -> infer -> align; the masks and the world stay fixed.
  # With train.start=pooled each fold starts from the pretrain stage's model (its folder is a dep, a marker otherwise).
  train:
    matrix:
      dataset: ${pipeline.datasets}
      method: ${pipeline.methods}
      seed: ${pipeline.seeds}
    cmd: python -m stages.train dataset=${item.dataset} +method=${item.method} seed=${item.seed}
    deps:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.masks}/${item.method}
      - ${weights_file}
      - ${pipeline.results}/${pipeline.layout.pooled}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.models}/${item.method}
      - ${pipeline.results}/${pipeline.layout.code}/train.json
    params:
      - train
      - model   # the composed choice (conf/config.yaml's defaults) with its values
    outs:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.models}/${item.method}
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.timing}/train/${item.method}.json
    plots:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.training}/${item.method}:
          cache: false
          x: step

  # Mask quality (synthetic: precision/recall against the world's labels) and validation mAP, one metrics file.
  collect_metrics:
    foreach: ${pipeline.datasets}
    do:
      cmd: python -m stages.collect_metrics dataset=${item}
      deps:
        - ${pipeline.results}/${item}/${pipeline.layout.masks}
        - ${pipeline.results}/${item}/${pipeline.layout.detector_digest}   # the seeds' models (not their alignments)
        - ${pipeline.results}/${pipeline.layout.code}/collect_metrics.json
      params:
        - pipeline.seeds
      metrics:
        - ${pipeline.results}/${item}/${pipeline.layout.method_metrics}:
            cache: false

  infer:
    matrix:
      dataset: ${pipeline.datasets}
      method: ${pipeline.methods}
      seed: ${pipeline.seeds}
    cmd: python -m stages.infer dataset=${item.dataset} +method=${item.method} seed=${item.seed}
    deps:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.models}/${item.method}
      - ${pipeline.results}/${pipeline.layout.code}/infer.json
    params:
      - infer
      - model
    outs:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.detections}/${item.method}
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.timing}/infer/${item.method}.json

  # Every mask method with every study and extra aligner (conf/roster.yaml's method_aligners: both lists in one);
  # each tracks its own aligner's key, which holds every part it composes (fused: its coarse aligner and the SIFT
  # refinement; sift_masked: the baseline's SIFT settings).
  align:
    matrix:
      dataset: ${pipeline.datasets}
      method: ${pipeline.methods}
      aligner: ${pipeline.method_aligners}
      seed: ${pipeline.seeds}
    cmd: python -m stages.align dataset=${item.dataset} +method=${item.method} +aligner=${item.aligner} seed=${item.seed}
    deps:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.detections}/${item.method}
      # the detections' seconds: the per-pair figures count the query's network
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.timing}/infer/${item.method}.json
      # the learned backends' weights (fetch_weights runs first; the pinned file never changes, so it re-runs nothing)
      - ${feature_weights.xfeat}
      - ${pipeline.results}/${pipeline.layout.code}/align/${item.aligner}.json
    params:
      - aligners.${item.aligner}
      - rectify.reference_width
    outs:
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.alignment}/${item.method}-${item.aligner}.csv
      - ${pipeline.results}/${item.dataset}/${pipeline.layout.seeds}/${item.seed}/${pipeline.layout.timing}/align/${item.method}-${item.aligner}.csv

  score:
    foreach: ${pipeline.datasets}
    do:
      cmd: python -m stages.score dataset=${item}
      deps:
        - ${pipeline.results}/${item}/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
        - ${pipeline.results}/${item}/${pipeline.layout.alignment}
        - ${pipeline.results}/${item}/${pipeline.layout.timing}
        - ${pipeline.results}/${item}/${pipeline.layout.seeds}
        - ${pipeline.results}/${pipeline.layout.code}/score.json
      params:
        - score
        - pipeline.seeds
      metrics:
        - ${pipeline.results}/${item}/${pipeline.layout.scores}:
            cache: false
      outs:
        - ${pipeline.results}/${item}/${pipeline.layout.timings}
      plots:
        - ${pipeline.results}/${item}/${pipeline.layout.cdf}:
            cache: false
            template: cdf_by_combination
            x: error_px
            y: cdf
            title: Error CDF per combination

  report:
    foreach: ${pipeline.datasets}
    do:
      cmd: python -m stages.report dataset=${item}
      deps:
        - ${pipeline.results}/${item}/${pipeline.layout.scores}
        - ${pipeline.results}/${item}/${pipeline.layout.timings}
        - ${pipeline.results}/${item}/${pipeline.layout.timing}
        - ${pipeline.results}/${item}/${pipeline.layout.alignment}
        - ${pipeline.results}/${item}/${pipeline.layout.masks}
        - ${pipeline.results}/${item}/${pipeline.layout.seeds}
        - ${pipeline.results}/${item}/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
        - ${pipeline.results}/${pipeline.layout.code}/report.json
      params:
        - score
        - report
        - pipeline.seeds
      outs:
        - ${pipeline.results}/${item}/${pipeline.layout.report}
        - ${pipeline.results}/${item}/${pipeline.layout.report_html}
        - ${pipeline.results}/${item}/${pipeline.layout.timing_report}
        - ${pipeline.results}/${item}/${pipeline.layout.stats}
        - ${pipeline.results}/${item}/${pipeline.layout.figures}

  # Across datasets: one table from every dataset's scores. DVC cannot make a dependency list from a list variable
  # (`deps: ${list}` and `- ${list}` both fail to parse in DVC 3.67, and a foreach makes one stage per item), so
  # the score files are written out here for pipeline.yaml's datasets; tests/test_config.py checks that they are
  # exactly pipeline.datasets' scores: add a line here when you add a dataset there.
  summary:
    cmd: python -m stages.summary
    deps:
      - ${pipeline.results}/synthetic/${pipeline.layout.scores}
      - ${pipeline.results}/${pipeline.layout.code}/summary.json
    params:
      - score.reference_width
      - score.failure_px
    outs:
      - ${pipeline.results}/${pipeline.layout.summary}:
          cache: false

  # Teach and repeat in simulation: only the synthetic dataset has a world to drive in. plan_navigation (a second)
  # names the combinations (the report's representatives and best-fused) and records what each drive is made of:
  # its aligner's settings and code digest, its detector's sha256. navigate depends on that plan, so adding or
  # re-running another aligner re-runs the plan only. The report cannot depend on navigate in turn: its
  # navigation section shows the last navigate run.
  plan_navigation:
    cmd: python -m stages.plan_navigation dataset=synthetic
    deps:
      - ${pipeline.results}/synthetic/${pipeline.layout.seeds}/${seed}/${pipeline.layout.models}
      - ${pipeline.results}/synthetic/${pipeline.layout.stats}
      - ${pipeline.results}/synthetic/${pipeline.layout.scores}
      - ${pipeline.results}/synthetic/${pipeline.layout.timings}
      - ${pipeline.results}/${pipeline.layout.code}/align
      - ${pipeline.results}/${pipeline.layout.code}/plan_navigation.json
    params:
      - navigate.combinations
      - navigate.repeat.latency_s
      - navigate.latencies
      - navigate.fold
      # the representatives' aligners are known only at run time: every aligner
      - aligners
    outs:
      - ${pipeline.results}/synthetic/${pipeline.layout.navigation_plan}:
          cache: false

  navigate:
    cmd: python -m stages.navigate dataset=synthetic
    deps:
      - ${pipeline.results}/synthetic/${pipeline.layout.navigation_plan}
      - ${pipeline.results}/${pipeline.layout.code}/navigate.json
    params:
      - navigate
      - datasets.synthetic.loader
      - infer
      - model
      - rectify.pyramid_levels
      - rectify.reference_width
      - seed
    outs:
      - ${pipeline.results}/synthetic/${pipeline.layout.navigation}
      - ${pipeline.results}/${pipeline.layout.timing}/navigate/synthetic.json

  # The studies behind the results page (conf/studies/): each a pure function of the pipeline's outputs, written
  # under <dataset>/studies/. The synthetic-only ones need the world's labels or its schedule.
  # The ceiling: each aligner of studies.ceiling.aligners handed the world's own static instances (one stage per
  # aligner, so that a changed aligner re-runs its own row), then the figures from every row.
  ceiling_align:
    foreach: ${studies.ceiling.aligners}
    do:
      cmd: python -m stages.ceiling_align dataset=synthetic +aligner=${item}
      deps:
        - ${pipeline.results}/synthetic/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
        - ${pipeline.results}/${pipeline.layout.code}/ceiling_align.json
        - ${pipeline.results}/${pipeline.layout.code}/align/${item}.json
        - ${feature_weights.xfeat}
        - ${feature_weights.aliked_n16}
      params:
        - studies.ceiling.name
        - studies.ceiling.min_area_fraction
        - studies.ceiling.max_area_fraction
        - aligners.${item}
        - rectify.reference_width
      outs:
        - ${pipeline.results}/synthetic/${pipeline.layout.studies}/${studies.ceiling.name}/world-${item}.csv
        - ${pipeline.results}/${pipeline.layout.timing}/${studies.ceiling.name}/synthetic/align/world-${item}.csv

  ceiling:
    cmd: python -m stages.ceiling dataset=synthetic
    deps:
      - ${pipeline.results}/synthetic/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
      - ${pipeline.results}/synthetic/${pipeline.layout.alignment}/${pipeline.baseline.method}-${pipeline.baseline.aligner}.csv
      - ${pipeline.results}/synthetic/${pipeline.layout.alignment}/${pipeline.baseline.method}-sift.csv
      - ${pipeline.results}/synthetic/${pipeline.layout.studies}/${studies.ceiling.name}
      - ${pipeline.results}/${pipeline.layout.code}/ceiling.json
    params:
      - studies.ceiling
      - score.failure_px
      - score.reference_width
      - score.bootstrap
      - pipeline.baseline
    outs:
      - ${pipeline.results}/synthetic/${pipeline.layout.studies}/${studies.ceiling.name}.json
      - ${pipeline.results}/synthetic/${pipeline.layout.studies}/${studies.ceiling.name}.md

  versus_baseline:
    foreach: ${pipeline.datasets}
    do:
      cmd: python -m stages.versus_baseline dataset=${item}
      deps:
        - ${pipeline.results}/${item}/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
        - ${pipeline.results}/${item}/${pipeline.layout.alignment}
        - ${pipeline.results}/${item}/${pipeline.layout.seeds}
        - ${pipeline.results}/${pipeline.layout.code}/versus_baseline.json
      params:
        # the roster's combinations reach it as files (the alignment folders), as they reach score: a new
        # aligner or method re-runs it through its data, not through its definition
        - studies.versus_baseline
        - pipeline.seeds
        - pipeline.baseline
      outs:
        - ${pipeline.results}/${item}/${pipeline.layout.studies}/${studies.versus_baseline.name}.json
        - ${pipeline.results}/${item}/${pipeline.layout.studies}/${studies.versus_baseline.name}.md
        - ${pipeline.results}/${item}/${pipeline.layout.studies}/${studies.versus_baseline.name}.png

  baseline_by_hour:
    cmd: python -m stages.baseline_by_hour dataset=synthetic
    deps:
      - ${pipeline.results}/synthetic/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
      - ${pipeline.results}/${pipeline.layout.code}/baseline_by_hour.json
      # the aligners it builds from conf: its own digest does not hold their code
      - ${pipeline.results}/${pipeline.layout.code}/align/sift.json
      - ${pipeline.results}/${pipeline.layout.code}/align/sift_study.json
    params:
      - studies.baseline_by_hour
      - aligners.sift
      - aligners.sift_study
      - pipeline.baseline.method
    outs:
      - ${pipeline.results}/synthetic/${pipeline.layout.studies}/${studies.baseline_by_hour.name}.json
      - ${pipeline.results}/synthetic/${pipeline.layout.studies}/${studies.baseline_by_hour.name}.md

  # The detector studies read every seed's models and detections; they depend on this digest of them instead of
  # the seeds folder, which also holds the alignments (a changed aligner leaves the digest's bytes).
  detector_digest:
    foreach: ${pipeline.datasets}
    do:
      cmd: python -m stages.detector_digest dataset=${item}
      deps:
        - ${pipeline.results}/${item}/${pipeline.layout.seeds}
        - ${pipeline.results}/${pipeline.layout.code}/detector_digest.json
      params:
        - pipeline.methods
        - pipeline.seeds
      outs:
        - ${pipeline.results}/${item}/${pipeline.layout.detector_digest}:
            cache: false

  detector_crossval:
    foreach: ${pipeline.datasets}
    do:
      cmd: python -m stages.detector_crossval dataset=${item}
      deps:
        - ${pipeline.results}/${item}/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
        - ${pipeline.results}/${item}/${pipeline.layout.masks}
        - ${pipeline.results}/${item}/${pipeline.layout.detector_digest}
        - ${pipeline.results}/${pipeline.layout.code}/detector_crossval.json
      params:
        - studies.detector_crossval   # holds the resolved infer.min_score / mask_threshold / precision / threads
        - model
        - pipeline.seeds
      outs:
        - ${pipeline.results}/${item}/${pipeline.layout.studies}/${studies.detector_crossval.name}.json
        - ${pipeline.results}/${item}/${pipeline.layout.studies}/${studies.detector_crossval.name}.md

  detector_labels:
    cmd: python -m stages.detector_labels dataset=synthetic
    deps:
      - ${pipeline.results}/synthetic/${pipeline.layout.rectified}/${pipeline.layout.rectified_meta}
      - ${pipeline.results}/synthetic/${pipeline.layout.masks}
      - ${pipeline.results}/synthetic/${pipeline.layout.detector_digest}
      - ${pipeline.results}/${pipeline.layout.code}/detector_labels.json
    params:
      - studies.detector_labels   # holds the resolved infer.max_area_fraction
      - pipeline.seeds
    outs:
      - ${pipeline.results}/synthetic/${pipeline.layout.studies}/${studies.detector_labels.name}.json
      - ${pipeline.results}/synthetic/${pipeline.layout.studies}/${studies.detector_labels.name}.md

  # The results page and the README's answer, across datasets (as the summary, the datasets' files are listed here:
  # add a dataset's lines when you add it to pipeline.datasets). The page and its facts are committed to git
  # (cache: false); the stage also rewrites the answer block of README.md, between its markers.
  results_page:
    cmd: python -m stages.results_page
    deps:
      - ${pipeline.results}/synthetic/${pipeline.layout.scores}
      - ${pipeline.results}/synthetic/${pipeline.layout.stats}
      - ${pipeline.results}/synthetic/${pipeline.layout.report}
      - ${pipeline.results}/synthetic/${pipeline.layout.timing_report}
      - ${pipeline.results}/synthetic/${pipeline.layout.studies}
      - ${pipeline.results}/${pipeline.layout.code}/results_page.json
    params:
      - results_page
      - studies
      - pipeline.baseline
      - pipeline.datasets
    outs:
      - ${results_page.markdown}:
          cache: false
    metrics:
      - ${results_page.facts}:
          cache: false
