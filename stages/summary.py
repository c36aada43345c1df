"""Stage `summary`: every combination's mean and median error and failure rate on each dataset of
``pipeline.datasets`` that has scores (``landmarks.evaluate.summary``).

Reads each dataset's ``layout.scores``; writes ``layout.results_root / layout.names["summary"]`` (``<results>/
summary.md``), a DVC stage of its own after every dataset's score stage.
"""

from __future__ import annotations

import json

from omegaconf import DictConfig

from landmarks.artifacts.atomic import write_text_atomic
from landmarks.evaluate.summary import cross_dataset_summary
from stages.cli import layout_of, stage_main


def run(cfg: DictConfig) -> None:
    layouts = {name: layout_of(cfg, name) for name in cfg.pipeline.datasets}
    scores = {name: json.loads(lay.scores.read_text()) for name, lay in layouts.items() if lay.scores.is_file()}
    for name in layouts.keys() - scores.keys():
        print(f"note: {name} has no scores yet ({layouts[name].scores}); left out")
    md = cross_dataset_summary(scores, failure_px=cfg.score.failure_px, reference_width=cfg.score.reference_width)
    if md is None:
        print("no dataset has scores yet")
        return
    layout = layout_of(cfg)
    path = layout.results_root / layout.names["summary"]
    write_text_atomic(path, md)
    print(f"summary -> {path}")


main = stage_main(run)

if __name__ == "__main__":
    main()
