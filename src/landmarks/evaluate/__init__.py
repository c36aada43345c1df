"""Statistics, tables and figures of the score and report stages, and the study's chain that assembles them.

Pure functions: arrays, DataFrames and dataclasses in, the same (or matplotlib Figures) out; no file I/O, except
:mod:`~landmarks.evaluate.report_inputs`, which reads the mask and detector stages' metrics and galleries.

- :mod:`~landmarks.evaluate.errors`: absolute errors, empirical CDF, failure rate, timing, :class:`Scores`.
- :mod:`~landmarks.evaluate.stats`: representatives, the study's meaningfulness test (OLS + Šidák), Kruskal-Wallis.
- :mod:`~landmarks.evaluate.inference`: the calibrated meaningfulness test (rank correlation, place-block
  permutations), Wilcoxon and Friedman on per-place mean errors, bootstrap intervals over places.
- :mod:`~landmarks.evaluate.analysis`: the score and report stages' statistics over every training seed (``Runs``,
  :func:`score_runs`, :func:`analyse`, the verdict).
- :mod:`~landmarks.evaluate.tables`: Tables 1-3, all combinations, cross-dataset summary, markdown.
- :mod:`~landmarks.evaluate.figures`: CDF grid (Figure 18), error distributions (Figure 19), one CDF plot.
- :mod:`~landmarks.evaluate.settings`: ``conf/score.yaml`` and the viewer's settings as plain values.
- :mod:`~landmarks.evaluate.scoring`: the score stage in one call (``scores.json``, ``cdf.csv``).
- :mod:`~landmarks.evaluate.report`: the report stage in one call (Markdown, HTML, ``stats.json``, figures), from
  :mod:`~landmarks.evaluate.mask_sections` and :mod:`~landmarks.evaluate.viewer_sections` (the failure viewer).
- :mod:`~landmarks.evaluate.summary`: the cross-dataset summary (``summary.md``).
"""

from landmarks.evaluate.errors import (
    BASELINE,
    Scores,
    absolute_errors,
    area_under_cdf,
    cdf_grid,
    cdf_on_grid,
    clipped_mean_error,
    ecdf,
    errors_by_combination,
    failure_rate,
    mean_error_excluding_failures,
    scale_px,
    score,
    score_frame,
    seconds_per_pair,
    split_combination,
)
from landmarks.evaluate.stats import (
    DifferenceTest,
    Meaningfulness,
    difference_test,
    meaningfulness_test,
    meaningfulness_tests,
    rank_aligners,
    select_representatives,
    sidak_level,
)
from landmarks.evaluate.tables import (
    cross_dataset_table,
    error_table,
    meaningfulness_table,
    scores_table,
    timing_table,
    to_markdown,
)

# Figures are not imported here: importing matplotlib costs time the score stage does not need.

__all__ = [
    "BASELINE",
    "DifferenceTest",
    "Meaningfulness",
    "Scores",
    "absolute_errors",
    "area_under_cdf",
    "cdf_grid",
    "cdf_on_grid",
    "clipped_mean_error",
    "cross_dataset_table",
    "difference_test",
    "ecdf",
    "error_table",
    "errors_by_combination",
    "failure_rate",
    "meaningfulness_table",
    "meaningfulness_test",
    "meaningfulness_tests",
    "mean_error_excluding_failures",
    "rank_aligners",
    "scale_px",
    "score",
    "score_frame",
    "scores_table",
    "seconds_per_pair",
    "select_representatives",
    "sidak_level",
    "split_combination",
    "timing_table",
    "to_markdown",
]
