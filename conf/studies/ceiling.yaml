# @package studies.ceiling
# The ceiling of landmarks (landmarks.evaluate.studies.ceiling): every evaluation image's static instances, from the
# synthetic world's label images, handed to these aligners as detections (`world-<aligner>`), compared per pair
# condition with the ground truth and, on the same pairs, with the reference baselines' alignments.
# stages/ceiling_align.py writes each aligner's <results>/<dataset>/studies/ceiling/world-<aligner>.csv (one DVC stage
# per aligner), then stages/ceiling.py <results>/<dataset>/studies/ceiling.{json,md}.
name: ceiling
# the aligners the README and docs/results.md, docs/persistent.md cite
aligners: [steered, steered_aliked, sift_masked, fused]
# the instances kept: at least this share of the evaluation image (smaller ones are too small to detect) and at most
# what the infer stage keeps of a detection
min_area_fraction: 0.001
max_area_fraction: ${infer.max_area_fraction}
# the alignment tables compared with, each of the baseline method (pipeline.baseline.method): the strongest baseline
# first, then SIFT. The failure threshold and the bootstrap over places are the score stage's (conf/score.yaml).
references: ["${pipeline.baseline.aligner}", sift]
