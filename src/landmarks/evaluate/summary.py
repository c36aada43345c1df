"""The cross-dataset summary: every combination's mean and median error and failure rate on each scored dataset."""

from __future__ import annotations

from collections.abc import Mapping

from landmarks.evaluate.errors import Scores
from landmarks.evaluate.tables import cross_dataset_table, to_markdown


def cross_dataset_summary(score_dicts: Mapping[str, Mapping[str, Mapping]], *, failure_px: float,
                          reference_width: float) -> str | None:
    """``summary.md`` from each dataset's ``scores.json`` (``{dataset: scores.json as read}``, in column order).

    Datasets aligned without ground truth have nothing to compare and are left out; None when no dataset is left.
    """
    scores = {name: {k: Scores.from_dict(v) for k, v in raw.items()} for name, raw in score_dicts.items()
              if not any(v.get("ground_truth") is False for v in raw.values())}
    if not scores:
        return None
    table = cross_dataset_table(scores, metrics=("mean_error_px", "median_error_px", "failure_rate"))
    return "\n".join([
        "# Cross-dataset summary", "",
        f"Mean / median absolute error in pixels at {reference_width} px wide and failure rate "
        f"(error > {failure_px:g} px) per combination and dataset.", "",
        to_markdown(table), "",
    ])
