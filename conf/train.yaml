# @package train
epochs: 4
batch_size: 2
lr: 0.005
warmup_iters: 50
val_fraction: 0.1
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
