# @package studies.detector_crossval
# Each fold's detector against its method's masks on the images it never trained on (the other folds' masked
# images), pooled over the folds, overall and per condition (`python -m stages.detector_crossval dataset=<d>`;
# landmarks.evaluate.studies.detector_crossval). Writes <results>/<dataset>/studies/<name>.{json,md}.
name: detector_crossval
# At most this many held-out images per fold, spread over places and traversals (deterministic; null: all): it runs
# in the default `dvc repro`, one detector pass per image. 60 keeps every held-out image of the real sets
# (stromovka: 60 per fold, planetarium: 30); the synthetic world's single fold has none.
max_images_per_fold: 60
# The detector runs as the infer stage runs it: its score filter (before its area filter), mask threshold,
# precision and threads.
min_score: ${infer.min_score}
mask_threshold: ${infer.mask_threshold}
precision: ${infer.precision}
threads: ${infer.threads}
