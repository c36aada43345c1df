# The composed configuration of every stage (`python -m stages.<name> [overrides]`).
# Parameter values live once, in the group files below. DVC reads them through params.yaml, their composition with
# every dataset, method and aligner (conf/study.yaml; `python -m stages.params` after an edit here).
# Choose a mask method and an aligner with `+method=...` / `+aligner=...` (they are not in the defaults list:
# a stage run without them covers every method/aligner of conf/roster.yaml).
defaults:
  - pipeline
  - roster   # the pipeline's lists, generated from the roles (conf/roster.yaml)
  - dataset: synthetic
  - rectify
  - model: mobilenet
  - train
  - infer
  - score
  - report
  - navigate
  - teach
  # the studies behind the results page, each a stage of its own (conf/studies/<name>.yaml)
  - studies/ceiling
  - studies/versus_baseline
  - studies/detector_crossval
  - studies/detector_labels
  - studies/baseline_by_hour
  - results_page
  # multirun launcher: local (joblib, default) or slurm (submitit); conf/hydra/launcher/
  - override hydra/launcher: local
  # Log to the terminal only: no log files in the project root.
  - override hydra/job_logging: stdout
  - _self_

seed: 0
# Parallel workers for per-place work inside a stage (mask generation, rendering); 1 = serial.
n_jobs: 2
# Where `python -m stages.fetch_weights` puts the ImageNet MobileNetV2 weights (conf/model/mobilenet.yaml reads it).
weights_file: weights/mobilenet_v2-b0353104.pth
# The learned local features' weights (`python -m stages.fetch_weights` fetches them too; each name is its pin's).
feature_weights:
  xfeat: weights/xfeat-0f5187fd.pt
  xfeat_lighterglue: weights/xfeat_lighterglue-766102df.pt
  aliked_n16: weights/aliked_n16-5be87048.pth
  aliked_lightglue: weights/aliked_lightglue-d975e965.pth
  disk_depth: weights/disk_depth-9c2ee4de.pth
  disk_lightglue: weights/disk_lightglue-b5b21d47.pth

hydra:
  # No timestamped output folders: stages write only under pipeline.results, the layout DVC caches.
  output_subdir: null
  run:
    dir: .
  sweep:
    dir: multirun
    subdir: ${hydra.job.num}
  job:
    chdir: false
