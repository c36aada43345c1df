"""Statistics, tables and figures of the score and report stages, and the study's chain that assembles them.

Modules are imported one by one (this package imports nothing). Pure functions: arrays, DataFrames and dataclasses in, the same (or matplotlib Figures) out; no file I/O, except
:mod:`~landmarks.evaluate.report_inputs`, which reads the mask and detector stages' metrics and galleries.

- :mod:`~landmarks.evaluate.errors`: absolute errors, empirical CDF, failure rate, timing, :class:`Scores`.
- :mod:`~landmarks.evaluate.stats`: representatives, the study's meaningfulness test (OLS + Šidák), Kruskal-Wallis.
- :mod:`~landmarks.evaluate.inference`: the calibrated meaningfulness test (rank correlation, place-block
  permutations), Wilcoxon and Friedman on per-place mean errors, bootstrap intervals over places.
- :mod:`~landmarks.evaluate.analysis`: the score and report stages' statistics over every training seed (``Runs`` from ``landmarks.types``,
  :func:`score_runs`, :func:`analyse`, the verdict).
- :mod:`~landmarks.evaluate.tables`: Tables 1-3, all combinations, cross-dataset summary, markdown.
- :mod:`~landmarks.evaluate.figures`: CDF grid (Figure 18), error distributions (Figure 19), one CDF plot.
- :mod:`~landmarks.evaluate.settings`: ``conf/score.yaml`` and the viewer's settings as plain values.
- :mod:`~landmarks.evaluate.scoring`: the score stage in one call (``scores.json``, ``cdf.csv``).
- :mod:`~landmarks.evaluate.report`: the report stage in one call (Markdown, HTML, ``stats.json``, figures), from
  :mod:`~landmarks.evaluate.mask_sections` and :mod:`~landmarks.evaluate.viewer_sections` (the failure viewer).
- :mod:`~landmarks.evaluate.summary`: the cross-dataset summary (``summary.md``).
"""
