# @package train
epochs: 4
batch_size: 2
lr: 0.005
val_fraction: 0.1
