# @package studies.baseline_by_hour
# The baseline aligners against the map traversal for every query traversal, per hour and light condition, then same-
# against cross-condition (`python -m stages.baseline_by_hour`, landmarks.evaluate.studies.baseline_by_hour): writes
# <results>/<dataset>/studies/<name>.{json,md}. Another world: rectify it into its own results first, e.g.
#   python -m stages.rectify dataset.loader.seed=1 pipeline.results=results_world1 && \
#   python -m stages.baseline_by_hour dataset.loader.seed=1 pipeline.results=results_world1
name: baseline_by_hour
# conf/aligner/ names (aligners without detections), each built from its own file: the default SIFT and the study's.
aligners:
  - sift
  - sift_study
every: 1                          # align every k-th place only (quick tuning runs); 1: every place
failure_px: ${score.failure_px}
reference_width: ${score.reference_width}
