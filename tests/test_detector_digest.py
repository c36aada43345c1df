"""The detector_digest stage: its file's bytes change when a model or detections file does, never for an alignment,
so the detector studies (which depend on it instead of the seeds folder) stay cached when an aligner changes."""

from __future__ import annotations

import json
from pathlib import Path

from tiny import TINY, run_stage_inprocess

from landmarks.artifacts.folder_digest import folder_digest

METHODS = ["optflow", "temporal"]


def plant(results: Path) -> Path:
    seed = results / "synthetic" / "seeds" / "0"
    for method in METHODS:
        (seed / "models" / method).mkdir(parents=True)
        (seed / "models" / method / "fold0.pt").write_bytes(f"weights of {method}".encode())
    (seed / "detections" / "optflow").mkdir(parents=True)
    (seed / "detections" / "optflow" / "fold0.json").write_text("[]")
    (seed / "alignment").mkdir()
    (seed / "alignment" / "optflow-template.csv").write_text("pair_id,estimate_px\n0,1.0\n")
    return seed


def digest(results: Path) -> bytes:
    run_stage_inprocess("detector_digest", results, f"pipeline.methods=[{','.join(METHODS)}]", "pipeline.seeds=[0]",
                        world=TINY)
    return (results / "synthetic" / "detectors.json").read_bytes()


def test_the_digest_follows_the_detectors_and_not_the_alignments(tmp_path):
    results = tmp_path / "results"
    seed = plant(results)
    first = digest(results)
    doc = json.loads(first)
    assert doc["0"]["optflow"] == {"models": folder_digest(seed / "models" / "optflow"),
                                   "detections": folder_digest(seed / "detections" / "optflow")}
    assert doc["0"]["temporal"]["models"] and doc["0"]["temporal"]["detections"] is None  # not inferred yet

    (seed / "alignment" / "optflow-template.csv").write_text("pair_id,estimate_px\n0,2.0\n")
    assert digest(results) == first

    (seed / "models" / "temporal" / "fold0.pt").write_bytes(b"retrained")
    changed = json.loads(digest(results))
    assert changed["0"]["temporal"]["models"] != doc["0"]["temporal"]["models"]
    assert changed["0"]["optflow"] == doc["0"]["optflow"]


def test_a_folder_digest_covers_names_and_bytes(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "x.bin").write_bytes(b"1")
    first = folder_digest(tmp_path / "a")
    (tmp_path / "a" / "x.bin").rename(tmp_path / "a" / "y.bin")
    assert folder_digest(tmp_path / "a") != first
    assert folder_digest(tmp_path / "missing") is None
