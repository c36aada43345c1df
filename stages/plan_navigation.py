"""Stage `plan_navigation`: what the navigate stage drives, and exactly what those drives are made of.

Expands conf/navigate.yaml's combinations (``representatives`` and ``best-fused`` from the report's stats.json and
scores.json), takes each one's latency, and records for every driven combination its aligner's composed settings,
its aligner's code digest (the code stage's) and the sha256 of its detector file. Writes ``layout.navigation_plan``.
navigate depends on this file alone for what it drives: it runs again when a driven combination changes, not when
another aligner is added or re-run, and this stage (a second) re-runs instead.
"""

from __future__ import annotations

import json

from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts import require
from landmarks.artifacts.atomic import write_json_atomic
from landmarks.artifacts.code_digest import sha256_file
from landmarks.artifacts.timings import read_scores
from landmarks.navigation.combinations import combinations_to_drive, latencies
from landmarks.navigation.experiment import REFERENCES
from stages.cli import StageError, component, layout_of, stage_main, uses_detections


def drive_of(cfg: DictConfig, layout, name: str) -> dict:
    """One driven combination's inputs: its aligner's settings and code digest, its detector file's sha256."""
    method, aligner = name.split("-", 1)
    try:
        aligner_cfg = component(cfg, "aligner", aligner)
    except Exception as exc:  # a missing or broken aligner config: Hydra's message, on one line
        raise StageError(f"{name}: cannot compose aligner {aligner!r} ({str(exc).splitlines()[0]})") from None
    code = layout.results_root / cfg.pipeline.layout.code / "align" / f"{aligner}.json"
    drive = {"aligner": OmegaConf.to_container(aligner_cfg, resolve=True),
             "code": json.loads(require(code, "python -m stages.code").read_text())["sha256"]}
    if uses_detections(aligner_cfg):
        if method == cfg.pipeline.baseline.method:
            raise StageError(f"{name}: aligner {aligner!r} needs detections; pair it with a mask method")
        model = layout.model_of(method) / f"{layout.fold(cfg.navigate.fold)}.pt"
        drive["model"] = sha256_file(require(model, f"python -m stages.train +method={method}"))
    return drive


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    configured = OmegaConf.to_container(cfg.navigate, resolve=True)
    requested, mode = [str(name) for name in configured["combinations"]], configured["repeat"]["latency_s"]
    picks = {"representatives", "best-fused"} & set(requested)
    stats = json.loads(require(layout.stats, "python -m stages.report").read_text()) if picks else {}
    wants_scores = "best-fused" in requested or mode == "scores"
    scores = read_scores(require(layout.scores, "python -m stages.score"), layout.timings) if wants_scores else {}
    names = combinations_to_drive(requested, stats.get("representatives", []), scores, cfg.pipeline.baseline.method)
    plan = {"requested": requested, "latency_mode": mode, "combinations": names,
            "latency_s": latencies(mode, names, configured["latencies"], scores, str(layout.scores)),
            "drives": {name: drive_of(cfg, layout, name) for name in names if name not in REFERENCES}}
    write_json_atomic(layout.navigation_plan, plan)
    print(f"navigation plan: {', '.join(names)} -> {layout.navigation_plan}")


main = stage_main(run)

if __name__ == "__main__":
    main()
