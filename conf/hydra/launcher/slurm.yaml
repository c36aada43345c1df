# Multirun on a SLURM cluster through submitit: `python -m stages.align -m hydra/launcher=slurm +aligner=...`.
# Each job runs one stage invocation (one dataset x method x aligner) and writes into the same results layout as a
# local run, so put the project (and pipeline.results) on a filesystem the nodes share.
defaults:
  - submitit_slurm
partition: null      # your cluster's partition, e.g. hydra.launcher.partition=cpu
timeout_min: 60
cpus_per_task: 2
mem_gb: 8
nodes: 1
tasks_per_node: 1
array_parallelism: 32  # most jobs of one sweep running at once
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
