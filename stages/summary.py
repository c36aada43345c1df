"""Cross-dataset summary: every combination's mean error and failure rate on each dataset that has scores.

``python -m stages.summary`` writes ``<results>/summary.md``; the report stage refreshes it after each dataset's
report (it is a convenience view over the datasets' ``scores.json``, not a cached artifact of its own).
"""

from __future__ import annotations

import json

from omegaconf import DictConfig

from landmarks.artifacts.atomic import write_text_atomic
from landmarks.evaluate.errors import Scores
from landmarks.evaluate.tables import cross_dataset_table, to_markdown
from stages.cli import CONFIG_PATH, layout_of, resolve_path, stage_main


def known_datasets() -> list[str]:
    return sorted(p.stem for p in (CONFIG_PATH / "dataset").glob("*.yaml"))


def write_summary(cfg: DictConfig) -> str | None:
    scores = {}
    for name in known_datasets():
        path = layout_of(cfg, name).scores
        if path.is_file():
            raw = json.loads(path.read_text())
            if any(v.get("ground_truth") is False for v in raw.values()):
                continue  # aligned without ground truth: nothing to compare
            scores[name] = {k: Scores.from_dict(v) for k, v in raw.items()}
    if not scores:
        return None
    table = cross_dataset_table(scores, metrics=("mean_error_px", "median_error_px", "failure_rate"))
    md = "\n".join([
        "# Cross-dataset summary", "",
        f"Mean / median absolute error in pixels at {cfg.score.reference_width} px wide and failure rate "
        f"(error > {cfg.score.failure_px:g} px) per combination and dataset.", "",
        to_markdown(table), "",
    ])
    path = resolve_path(cfg.pipeline.results) / "summary.md"
    write_text_atomic(path, md)
    return str(path)


def run(cfg: DictConfig) -> None:
    path = write_summary(cfg)
    print(f"summary -> {path}" if path else "no dataset has scores yet")


main = stage_main(run)

if __name__ == "__main__":
    main()
