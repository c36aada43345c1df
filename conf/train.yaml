# @package train
epochs: 4
batch_size: 2
lr: 0.005
warmup_iters: 50
# After warm-up: "step" (x 0.1 after fit's lr_steps epochs, none here: a constant rate) or "cosine" (decays to 0 over
# all epochs; a resumed run must then keep `epochs`).
lr_schedule: step
# Early stopping on the validation metric early_stop_metric (metrics.METRIC_NAMES: bbox_map, bbox_map_50, segm_map,
# segm_map_50): stop after that many epochs without improvement and keep the best epoch's weights; 0: off (all
# epochs, the last epoch's weights). Off without validation images.
early_stop_patience: 0
early_stop_metric: segm_map
# Photometric augmentation of the training images (landmarks.detect.augment): night and seasons imitated by
# exposure, gamma, colour temperature, blur, motion blur, sensor noise, plus a horizontal flip; each effect with its
# probability (_p) and a range [lo, hi] (exposure_gain and gamma log-uniform). Deterministic per (seed, epoch,
# image); validation images are never augmented.
#
# The default run keeps augmentation off, the step schedule and no early stopping: the training the README's timing
# and the current measurements describe. The robust preset, what issue 19's measurement uses (docs/detector.md):
#   DVC:   dvc exp run -S 'conf/train.yaml:augment.enabled=true' -S 'conf/train.yaml:epochs=12'
#                      -S 'conf/train.yaml:lr_schedule=cosine' -S 'conf/train.yaml:early_stop_patience=3'
#   Hydra: python -m stages.train +method=optflow train.augment.enabled=true train.epochs=12
#                      train.lr_schedule=cosine train.early_stop_patience=3
augment:
  enabled: false
  exposure_p: 0.8
  exposure_gain: [0.125, 2.0]  # three stops darker to one brighter
  gamma_p: 0.5
  gamma: [0.67, 1.5]
  temperature_p: 0.5
  temperature: [-0.3, 0.3]  # red x exp(t), blue x exp(-t): t > 0 warmer (street light), t < 0 bluer (dusk, snow)
  blur_p: 0.3
  blur_sigma: [0.3, 1.5]  # px at the training (evaluation) resolution
  motion_blur_p: 0.2
  motion_blur_length: [3, 9]  # px, a horizontal box kernel (a long exposure while driving)
  noise_p: 0.5
  shot_noise: [0.0, 0.05]  # std at full scale; std sqrt(x) * s for intensity x in [0, 1]
  read_noise: [0.0, 0.03]  # std, intensity in [0, 1]
  flip_p: 0.5
# Step guards (landmarks.detect.train; issue 29, docs/detector.md "When training diverges"): every step's gradient is
# clipped to this total L2 norm (0: off), and a step whose loss is not finite or exceeds spike_factor x the median of
# the last spike_window accepted losses (0: only non-finite ones) is skipped; more than max_skipped_steps skipped in
# a row stops the training as diverged. The cap sits above every step of the default trainings, which it leaves as
# they were; it holds a from-scratch detector's first steps, whose gradients reach norms of 1e5-1e8.
grad_clip_norm: 200.0
spike_factor: 10.0
spike_window: 20
max_skipped_steps: 5
val_fraction: 0.1
# Where each detector starts (issue 19): "imagenet", the model's pretrained weights (model.weights), or "pooled", the
# pooled model of the dataset (stage pretrain: one detector trained on the masks of every pooled_sources dataset but
# this one, under <results>/pooled/<dataset>/seeds/<seed>/models/<method>/pooled.pt), then fine-tuned on the
# dataset's own masks as usual. The default run starts from imagenet (stage pretrain then writes only a marker).
# The comparison (docs/detector.md):
#   dvc exp run -S 'conf/pipeline.yaml:datasets=[synthetic,planetarium,stromovka]' -S 'conf/train.yaml:start=pooled'
start: imagenet
# The candidate sources of a pooled model; the target dataset is always left out.
pooled_sources: [synthetic, planetarium, stromovka]
skip_empty: false
# "auto" trains on a GPU when there is one; the same config runs on the CPU.
device: auto
threads: 2
# bfloat16 mixed precision where the device runs it natively (AMX / AVX512-BF16 CPUs, bf16 GPUs), else float32;
# or float32 / bfloat16 to force one (landmarks.detect.precision). Channels-last weights speed up CPU convolutions.
precision: auto
channels_last: true
# Per-epoch training checkpoints (resume after an interruption; relative to the project root). Only a cache: a
# finished model removes its checkpoints, and their names hash what the training depends on.
checkpoints: .checkpoints
