# The synthetic world at toy size: 6 places x 5 traversals at 320 x 160, the last traversal held out. For the inner
# loop (`make smoke`, with conf/experiment/smoke.yaml's short training): every stage runs in seconds, nothing it
# prints is a result. Its own name, so it never shares a folder with the default's results.
defaults:
  - synthetic
  - _self_
name: synthetic_tiny
loader:
  name: synthetic_tiny
  n_places: 6
  n_traversals: 5
  width: 320
  height: 160
split:
  n_eval_traversals: 1
max_train_images: 10
