# @package studies.versus_baseline
# Every combination against the baselines, per pair condition and over all pairs (`python -m stages.versus_baseline`,
# landmarks.evaluate.studies.versus_baseline): writes <results>/<dataset>/studies/<name>.{json,md,png}.
name: versus_baseline
# The baselines compared against (conf/aligner/ names, run with pipeline.baseline.method): the strongest first, then SIFT.
against:
  - ${pipeline.baseline.aligner}
  - sift
# Combinations besides the scored ones, e.g. [world-steered] (benchmarks/oracle_landmarks.py's files); compared when aligned.
extra_combinations: []
failure_px: ${score.failure_px}
reference_width: ${score.reference_width}
cdf_max_px: ${score.failure_px}   # the CDFs up to the failure threshold
alpha: ${score.alpha}
alternative: two-sided            # the Wilcoxon tests on places: better or worse than the baseline
bootstrap: ${score.bootstrap}     # the report's resamples of places
figure_best: 6                    # each CDF panel draws the baselines and this many combinations of lowest mean error
