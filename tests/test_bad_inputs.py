"""The bad-input corpus (tests/corpus/, see make_corpus.py there): every case ends with one clear line naming the
file, or is a documented, handled case; and nothing already computed is lost (issue 8).

Dataset cases go through the rectify stage's real command line, with a complete earlier rectified output already in
place: a failing run must leave it byte for byte as it was. Artifact cases (a corrupt checkpoint, model, mask or
detections file) go through the stage that reads the artifact, on the tiny world.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import PROJECT_ROOT
from tiny import last_line, run_stage

CORPUS = PROJECT_ROOT / "tests" / "corpus"
CASES = sorted(p.name for p in (CORPUS / "cases").iterdir())


def build_case(name: str, dest: Path) -> Path:
    shutil.copytree(CORPUS / "base", dest)
    case = CORPUS / "cases" / name
    if (case / "files").is_dir():
        shutil.copytree(case / "files", dest, dirs_exist_ok=True)
    if (case / "delete.txt").is_file():
        for rel in (case / "delete.txt").read_text().split():
            (dest / rel).unlink()
    return dest


def rectify(root: Path, results: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "stages.rectify", "dataset=folders", f"dataset.loader.root={root}",
           f"pipeline.results={results}", "rectify.width=128", "n_jobs=1"]
    return subprocess.run(cmd, cwd=PROJECT_ROOT, capture_output=True, text=True)


def tree(path: Path) -> dict[str, bytes]:
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def earlier_output(tmp_path_factory) -> Path:
    """A complete rectified output of the valid base dataset."""
    results = tmp_path_factory.mktemp("earlier") / "results"
    proc = rectify(CORPUS / "base", results)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return results


def test_corpus_is_complete():
    """The issue's list of bad inputs, each present in the corpus."""
    wanted = {"zero_byte_image", "truncated_image", "wrong_size", "grayscale", "non_numeric_ground_truth",
              "missing_ground_truth_line", "nan_shift", "duplicate_times", "unordered_times", "empty_traversal"}
    assert wanted <= set(CASES)


@pytest.mark.parametrize("name", CASES)
def test_dataset_case(tmp_path, earlier_output, name):
    expect, named = (CORPUS / "cases" / name / "expect.txt").read_text().splitlines()[:2]
    kind, _, text = expect.partition(" ")
    named = named.removeprefix("file").strip()
    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    before = tree(results)
    proc = rectify(build_case(name, tmp_path / "data"), results)
    if kind == "error":
        assert proc.returncode == 2, f"{name}: expected a clean failure\n{proc.stderr[-2000:]}"
        line = last_line(proc.stderr)
        assert "Traceback" not in proc.stderr, f"{name}: bare traceback\n{proc.stderr[-2000:]}"
        assert line.startswith("error: ") and text in line and named in line, f"{name}: {line!r}"
        assert tree(results) == before, f"{name}: the earlier output was touched"
    else:
        assert proc.returncode == 0, f"{name}: a handled case failed\n{proc.stderr[-2000:]}"
        table, n = text.split()
        rows = (results / "folders" / "rectified" / f"{table}.csv").read_text().strip().splitlines()
        assert len(rows) - 1 == int(n), f"{name}: {table}.csv has {len(rows) - 1} rows, expected {n}"


# --- artifacts: checkpoints, models, mask and detection files -------------------------------------------------


def one_line_error(proc: subprocess.CompletedProcess, *parts: str) -> None:
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    line = last_line(proc.stderr)
    assert line.startswith("error: ") and all(p in line for p in parts), line


def test_corrupt_model_file_names_it_and_keeps_the_detections(tiny, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    model = results / "synthetic" / "seeds" / "0" / "models" / "optflow" / "fold0.pt"
    model.write_bytes(model.read_bytes()[:1000])
    before = tree(results / "synthetic" / "seeds" / "0" / "detections")
    one_line_error(run_stage("infer", results, "+method=optflow", check=False), str(model))
    assert tree(results / "synthetic" / "seeds" / "0" / "detections") == before


@pytest.mark.parametrize("damage", ["truncated", "unknown_image", "wrong_size"])
def test_mask_file_that_does_not_match_its_images(tiny, tmp_path, damage):
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    masks = results / "synthetic" / "masks" / "optflow" / "fold0.json"
    doc = json.loads(masks.read_text())
    if damage == "truncated":
        masks.write_text(masks.read_text()[:500])
        message = "unreadable mask file"
    elif damage == "unknown_image":
        doc["images"][0]["image_key"] = "p999_t999"
        masks.write_text(json.dumps(doc))
        message = "p999_t999"
    else:
        doc["images"][0]["width"] *= 2
        masks.write_text(json.dumps(doc))
        message = ""
    before = tree(results / "synthetic" / "seeds" / "0" / "models")
    one_line_error(run_stage("train", results, "+method=optflow", check=False), str(masks), message)
    assert tree(results / "synthetic" / "seeds" / "0" / "models") == before


def test_detections_that_do_not_match_the_images(tiny, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    path = results / "synthetic" / "seeds" / "0" / "detections" / "optflow" / "fold0.json"
    doc = json.loads(path.read_text())
    dropped = sorted(doc)[0]
    del doc[dropped]
    path.write_text(json.dumps(doc))
    proc = run_stage("align", results, "+method=optflow", "+aligner=position", check=False)
    one_line_error(proc, str(path), "no detections")
    assert not (results / "synthetic" / "seeds" / "0" / "alignment" / "optflow-position.csv").exists()


def test_corrupt_checkpoint_is_reported_and_training_starts_over(tiny, tmp_path):
    """A checkpoint is a cache of training time: a damaged one is reported in one line and ignored, and the model
    is the same as without it."""
    from stages.train import CHECKPOINTS

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    reference = (tiny / "synthetic" / "seeds" / "0" / "models" / "optflow" / "fold0.pt").read_bytes()
    # the stage names its checkpoint by a hash of its inputs: find it by making one first (interrupting is
    # the test_faults job; here we plant a damaged file under every name the stage could look for)
    folder = CHECKPOINTS / "synthetic" / "optflow"
    folder.mkdir(parents=True, exist_ok=True)
    key = _training_key(results)
    planted = folder / f"fold0-{key}.pt"
    planted.write_bytes(b"not a checkpoint")
    proc = run_stage("train", results, "+method=optflow")
    assert f"warning: {planted}: unreadable checkpoint" in proc.stderr
    import torch

    got = torch.load(results / "synthetic" / "seeds" / "0" / "models" / "optflow" / "fold0.pt", weights_only=True)
    want = torch.load(tiny / "synthetic" / "seeds" / "0" / "models" / "optflow" / "fold0.pt", weights_only=True)
    assert reference and all(torch.equal(got[k], want[k]) for k in want)
    assert not planted.exists()


def _training_key(results: Path) -> str:
    """The checkpoint key the train stage computes for the tiny world's optflow fold 0."""
    from hydra import compose, initialize_config_dir

    from stages.common import CONFIG_DIR
    from stages.train import training_key
    from tiny import TINY

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[*TINY, f"pipeline.results={results}", "+method=optflow"])
    return training_key(cfg, results / "synthetic" / "masks" / "optflow" / "fold0.json", 0)
