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
