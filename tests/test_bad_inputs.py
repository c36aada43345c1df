"""The bad-input corpus (tests/corpus/, see make_corpus.py there): every case ends with one clear line naming the
file, or is a documented, handled case; and nothing already computed is lost (issue 8).

Dataset cases go through the rectify stage's real command line, with a complete earlier rectified output already in
place: a failing run must leave it byte for byte as it was. Artifact cases (a corrupt checkpoint, model, mask or
detections file) go through the stage that reads the artifact, on a copy of the shared tiny world (conftest's ``tiny``), in-process (the
same ``run`` and one-line policy); one of them, and four dataset cases, through the real command line (exit code 2,
the line last on stderr, no traceback).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from conftest import PROJECT_ROOT
from tiny import last_line, run_stage, run_stage_inprocess

CORPUS = PROJECT_ROOT / "tests" / "corpus"
CASES = sorted(p.name for p in (CORPUS / "cases").iterdir())
# Run through the real command line too (the rest in-process: the same `run` and the same one-line policy,
# error_line, without a Python start per case): an error in the data, one in the config, a warning, a handled case.
SUBPROCESS_CASES = ["zero_byte_image_run1_0", "config_width_abc", "unlisted_traversal_folder", "exif_rotated_180"]


@dataclass
class Expectation:
    kind: str  # error | ok | warn
    text: str
    named: str
    table: str = ""
    rows: int = 0
    overrides: tuple[str, ...] = ()
    env: tuple[str, ...] = ()
    column: tuple[str, str, tuple[str, ...]] | None = None  # (table, column, its sorted distinct values)


def expectation(name: str) -> Expectation:
    lines = (CORPUS / "cases" / name / "expect.txt").read_text().splitlines()
    kind, _, rest = lines[0].partition(" ")
    named = lines[1].removeprefix("file").strip()
    extra = dict(line.partition(" ")[::2] for line in lines[2:])
    overrides, env = tuple(extra.get("overrides", "").split()), tuple(extra.get("env", "").split())
    if kind == "error":
        return Expectation(kind, rest, named, overrides=overrides, env=env)
    column = None
    if "column" in extra:
        table, name, values = extra["column"].split(" ", 2)
        column = (table, name, tuple(values.split(",")))
    table, rows, *text = rest.split(" ")
    return Expectation(kind, " ".join(text), named, table, int(rows), overrides, env, column)


def build_case(name: str, dest: Path) -> Path:
    shutil.copytree(CORPUS / "base", dest)
    case = CORPUS / "cases" / name
    if (case / "files").is_dir():
        for path in sorted((case / "files").rglob("*")):
            target = dest / path.relative_to(case / "files")
            if path.is_file():
                if target.is_dir():
                    shutil.rmtree(target)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(path, target)
    for spec, action in (("copy.txt", "copy"), ("truncate.txt", "truncate")):
        if (case / spec).is_file():
            for line in (case / spec).read_text().splitlines():
                a, b = line.split("\t")
                if action == "copy":
                    (dest / b).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(dest / a, dest / b)
                else:
                    (dest / a).write_bytes((dest / a).read_bytes()[: int(b)])
    if (case / "delete.txt").is_file():
        for rel in (case / "delete.txt").read_text().splitlines():
            (dest / rel).unlink()
    return dest


def rectify_args(root: Path, results: Path, *extra: str) -> list[str]:
    return ["dataset=folders", f"dataset.loader.root={root}", f"pipeline.results={results}", "rectify.width=128",
            "n_jobs=1", *extra]


def rectify(root: Path, results: Path, *extra: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "stages.rectify", *rectify_args(root, results, *extra)]
    return subprocess.run(cmd, cwd=PROJECT_ROOT, capture_output=True, text=True)


def rectify_in_process(root: Path, results: Path, *extra: str) -> tuple[str | None, str, object]:
    """Run the rectify stage's ``run`` here: (its one error line or None, what it wrote on stderr, the config).
    Anything but a handled error propagates (a bug: the test fails with its traceback)."""
    from hydra import compose, initialize_config_dir

    from stages import rectify as stage
    from stages.cli import CONFIG_DIR, handled_error, run_checked

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        try:
            cfg = compose(config_name="config", overrides=rectify_args(root, results, *extra))
        except Exception as exc:  # an override Hydra itself refuses: its message is one line too
            return f"error: {exc}".splitlines()[0], "", None
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        line = handled_error(lambda: run_checked(stage.run, cfg))
    return line, err.getvalue(), cfg


def tree(path: Path) -> dict[str, bytes]:
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def earlier_output(tmp_path_factory) -> Path:
    """A complete rectified output of the valid base dataset (results/base/, the name of its root folder)."""
    results = tmp_path_factory.mktemp("earlier") / "results"
    line, _, _ = rectify_in_process(CORPUS / "base", results)
    assert line is None, line
    return results


def test_corpus_is_complete():
    """The issue's list of bad inputs, each present in the corpus, and more than a hundred cases in all."""
    wanted = {"zero_byte_image_run1_0", "truncated_image_run1_0", "wrong_size", "grayscale", "non_numeric_ground_truth",
              "missing_ground_truth_line", "nan_shift", "duplicate_times", "unordered_times", "empty_traversal",
              "place_collision_leading_zero_run1", "place_collision_suffix_run1", "nan_time_run1",
              "duplicate_ground_truth_line", "not_an_image_notes_txt", "unlisted_traversal_folder",
              "ground_truth_not_evaluated", "exif_rotated_180", "times_empty_file", "times_header_only",
              "config_width_0", "config_width_abc", "calibration_matrix_2x3",
              # issue 33's third round: one case of each class it names
              "config_root_not_set", "config_n_jobs_abc", "config_seed_minus1", "env_lock_wait_abc",
              "sixteen_bit_hot_pixel", "float_samples_tiff", "ground_truth_beyond_width", "config_pipeline_seeds_0_0",
              "condition_labels_differ_in_case", "dataset_name_parent", "one_traversal", "config_pipeline_seeds_empty",
              "ground_truth_byte_order_mark", "duplicate_ground_truth_other_value"}
    assert wanted <= set(CASES), wanted - set(CASES)
    assert len(CASES) >= 194  # 154 before issue 33, which asked for 40 more
    kinds = {expectation(n).kind for n in CASES}
    assert kinds == {"error", "ok", "warn"}


def check_outcome(name: str, want: Expectation, line: str | None, stderr: str, results: Path, dataset: str,
                  before: dict) -> None:
    if want.kind == "error":
        assert line is not None, f"{name}: expected a clean failure, it succeeded\n{stderr[-2000:]}"
        assert "\n" not in line and "Traceback" not in stderr, f"{name}: not one line\n{stderr[-2000:]}"
        assert line.startswith("error: ") and want.text in line and want.named in line, f"{name}: {line!r}"
        assert tree(results) == before, f"{name}: the earlier output was touched"
        return
    assert line is None, f"{name}: a handled case failed: {line}"
    rows = (results / dataset / "rectified" / f"{want.table}.csv").read_text().strip().splitlines()
    assert len(rows) - 1 == want.rows, f"{name}: {want.table}.csv has {len(rows) - 1} rows, expected {want.rows}"
    warnings = [ln for ln in stderr.splitlines() if ln.startswith("warning: ")]
    if want.kind == "warn":
        assert any(want.text in w and want.named in w for w in warnings), f"{name}: no warning naming it: {warnings}"
        meta = json.loads((results / dataset / "rectified" / "meta.json").read_text())
        assert any(want.text in w for w in meta["warnings"]), f"{name}: the warning is not recorded in meta.json"
    else:
        assert not warnings, f"{name}: unexpected warnings {warnings}"
    if want.column is not None:
        table, column, values = want.column
        with open(results / dataset / "rectified" / f"{table}.csv", newline="") as f:
            found = tuple(sorted({row[column] for row in csv.DictReader(f)}))
        assert found == values, f"{name}: {table}.csv's {column} holds {found}, expected {values}"


@pytest.mark.parametrize("name", CASES)
def test_dataset_case(tmp_path, earlier_output, monkeypatch, name):
    want = expectation(name)
    for assignment in want.env:
        monkeypatch.setenv(*assignment.split("=", 1))
    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    before = tree(results)
    root = build_case(name, tmp_path / "base")
    line, stderr, cfg = rectify_in_process(root, results, *want.overrides)
    # (an error case's name may not resolve: a mandatory value it interpolates is the case)
    dataset = cfg.dataset.name if cfg is not None and want.kind != "error" else "base"
    check_outcome(name, want, line, stderr, results, dataset, before)


@pytest.mark.parametrize("name", SUBPROCESS_CASES)
def test_dataset_case_command_line(tmp_path, earlier_output, name):
    """The one-line contract of the real command line: exit code 2, the line last on stderr, no traceback."""
    want = expectation(name)
    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    before = tree(results)
    proc = rectify(build_case(name, tmp_path / "base"), results, *want.overrides)
    line = None
    if want.kind == "error":
        assert proc.returncode == 2, f"{name}: expected exit code 2\n{proc.stderr[-2000:]}"
        line = last_line(proc.stderr)
    else:
        assert proc.returncode == 0, f"{name}: a handled case failed\n{proc.stderr[-2000:]}"
    check_outcome(name, want, line, proc.stderr, results, "base", before)


# --- the environment: where results go ----------------------------------------------------------------------


def test_results_path_that_is_a_file(tmp_path):
    results = tmp_path / "results"
    results.write_text("not a folder\n")
    line, _, _ = rectify_in_process(CORPUS / "base", results)
    assert line is not None and "\n" not in line and str(results) in line and "Not a directory" in line, line
    assert results.read_text() == "not a folder\n"


@pytest.mark.parametrize("code", ["EACCES", "EROFS", "ENOSPC"])
def test_unwritable_or_full_results_folder(tmp_path, earlier_output, monkeypatch, code):
    """A read-only folder or a full disk (simulated: the tests run as root, where a chmod does not stop writes, and
    mounting a tiny filesystem needs privileges): one line naming the path, the earlier output untouched."""
    import errno

    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    before = tree(results)
    err = getattr(errno, code)
    real_open, real_mkdir = os.open, os.mkdir

    def refuse_open(path, flags, *args, **kwargs):
        if flags & os.O_CREAT and str(path).startswith(str(results)) and not str(path).endswith(".lock"):
            raise OSError(err, os.strerror(err), str(path))
        return real_open(path, flags, *args, **kwargs)

    def refuse_mkdir(path, *args, **kwargs):
        if str(path).startswith(str(results)):
            raise OSError(err, os.strerror(err), str(path))
        return real_mkdir(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", refuse_open)
    if code != "ENOSPC":
        monkeypatch.setattr(os, "mkdir", refuse_mkdir)
    line, _, _ = rectify_in_process(CORPUS / "base", results, "rectify.width=64")
    monkeypatch.undo()
    assert line is not None and line.startswith("error: ") and "\n" not in line, line
    assert str(results) in line and os.strerror(err) in line, line
    assert tree(results) == before


def test_full_disk_on_a_real_tiny_filesystem(tmp_path, earlier_output):
    """The same on a real 1 MiB tmpfs where mounting is allowed (root, not in a restricted container)."""
    mnt = tmp_path / "tiny_fs"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        results = mnt / "results"
        shutil.copytree(earlier_output, results)
        with contextlib.suppress(OSError), open(mnt / "filler", "wb") as fh:
            while True:  # fill the disk to the last block
                fh.write(b"\0" * 4096)
                fh.flush()
        before = tree(results)
        line, _, _ = rectify_in_process(CORPUS / "base", results, "rectify.width=64")
        assert line is not None and "No space left on device" in line and "\n" not in line, line
        assert tree(results) == before
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def test_stray_leftovers_of_a_killed_run_do_not_block_rectify(tmp_path, earlier_output):
    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    (results / "base" / ".rectified.old" / "images").mkdir(parents=True)
    (results / "base" / ".rectified.old" / "images" / "x.png").write_bytes(b"x")
    (results / "base" / ".rectified.k3j4l.tmp").mkdir()  # the old naming, no owner: a dead writer's
    line, _, _ = rectify_in_process(CORPUS / "base", results)
    assert line is None, line
    assert sorted(p.name for p in (results / "base").iterdir()) == [".rectified.lock", "rectified"]


# --- artifacts that do not belong together --------------------------------------------------------------------


def test_corrupt_meta_json_is_one_line(tmp_path, earlier_output):
    from landmarks.artifacts import ArtifactError
    from landmarks.artifacts.rectified import Rectified

    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    meta = results / "base" / "rectified" / "meta.json"
    for damage in (meta.read_text()[:40], "", "[1, 2]"):
        meta.write_text(damage)
        with pytest.raises(ArtifactError) as exc:
            Rectified.open(meta.parent)
        assert str(meta) in str(exc.value) and "\n" not in str(exc.value)


def test_truncated_pairs_csv_is_refused_before_any_alignment(tmp_path, earlier_output):
    from landmarks.artifacts import ArtifactError
    from landmarks.artifacts.rectified import Rectified

    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    pairs = results / "base" / "rectified" / "pairs.csv"
    pairs.write_text(pairs.read_text().splitlines()[0] + "\n")
    with pytest.raises(ArtifactError, match="differ from what meta.json describes"):
        Rectified.open(pairs.parent)


def test_a_stale_alignment_is_not_scored_against_a_newer_rectify(tmp_path, earlier_output):
    """An alignment CSV records the rectified identity it was made from; after a new rectify (here: corrected
    ground truth) it is refused in one line naming it, not scored against the new ground truth."""
    import pandas as pd

    from landmarks.artifacts import ArtifactError
    from landmarks.artifacts.alignments import check_provenance
    from landmarks.artifacts.rectified import Rectified

    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    old = Rectified.open(results / "base" / "rectified")
    csv = results / "base" / "alignment" / "none-sift.csv"
    frame = pd.DataFrame({"pair_id": [p.pair_id for p in old.eval_pairs], "gt_px": 0.0, "rectified": old.identity})
    frame.attrs["path"] = csv
    check_provenance({"none-sift": frame}, old)  # the same artifact: fine
    root = build_case("base", tmp_path / "base")
    (root / "ground_truth.csv").write_text((root / "ground_truth.csv").read_text().replace("run2,1,-8", "run2,1,-9"))
    assert rectify_in_process(root, results)[0] is None
    new = Rectified.open(results / "base" / "rectified")
    assert new.identity != old.identity
    with pytest.raises(ArtifactError) as exc:
        check_provenance({"none-sift": frame}, new)
    assert str(csv) in str(exc.value) and old.identity in str(exc.value) and new.identity in str(exc.value)
    with pytest.raises(ArtifactError, match="records no rectified identity"):
        check_provenance({"none-sift": frame.drop(columns="rectified")}, new)


def test_stale_scores_are_not_reported_against_a_newer_rectify(tmp_path, earlier_output):
    """scores.json records the rectified identity per combination; the report refuses scores of another rectify."""
    from landmarks.artifacts import ArtifactError
    from landmarks.artifacts.alignments import check_scores_provenance
    from landmarks.artifacts.rectified import Rectified

    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    old = Rectified.open(results / "base" / "rectified")
    scores = {"none-sift": {"mean_error_px": 1.0, "rectified": old.identity}}
    check_scores_provenance(scores, old, "scores.json")  # the same artifact: fine
    assert rectify_in_process(CORPUS / "base", results, "rectify.width=64")[0] is None
    new = Rectified.open(results / "base" / "rectified")
    with pytest.raises(ArtifactError, match="python -m stages.score") as exc:
        check_scores_provenance(scores, new, "scores.json")
    assert "none-sift" in str(exc.value) and old.identity in str(exc.value)
    with pytest.raises(ArtifactError, match="records no rectified identity"):
        check_scores_provenance({"none-sift": {"mean_error_px": 1.0}}, new, "scores.json")


def test_a_reader_notices_a_swap_under_it(tmp_path, earlier_output):
    from landmarks.artifacts import ArtifactError
    from landmarks.artifacts.rectified import Rectified

    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    rect = Rectified.open(results / "base" / "rectified")
    rect.check_unchanged()
    assert rectify_in_process(CORPUS / "base", results, "rectify.width=64")[0] is None
    with pytest.raises(ArtifactError, match="changed while this stage read it"):
        rect.check_unchanged()


def test_identity_is_a_content_hash(tmp_path):
    """Same inputs and config: the same identity wherever the data lies; another config or image: another one."""
    import json as json_

    ids = []
    for k, extra in enumerate([(), (), ("rectify.width=64",)]):
        root = build_case("base", tmp_path / f"copy{k}" / "base")
        assert rectify_in_process(root, tmp_path / f"r{k}", *extra)[0] is None
        ids.append(json_.loads((tmp_path / f"r{k}" / "base" / "rectified" / "meta.json").read_text())["identity"])
    assert ids[0] == ids[1] != ids[2]


def test_two_recordings_get_two_results_folders(tmp_path):
    a = build_case("base", tmp_path / "garden")
    b = build_case("base", tmp_path / "parking lot")
    results = tmp_path / "results"
    assert rectify_in_process(a, results)[0] is None
    assert rectify_in_process(b, results)[0] is None
    assert sorted(p.name for p in results.iterdir()) == ["garden", "parking_lot"]


def test_truncated_pairs_csv_keeps_the_good_alignment(tiny, tmp_path):
    """The issue's case: a truncated pairs.csv replaced a good alignment CSV with an empty one. Now align stops in
    one line naming the artifact and the CSV stays as it was."""
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    run_stage_inprocess("align", results, "+method=none", "+aligner=sift")
    csv = results / "synthetic" / "alignment" / "none-sift.csv"
    good = csv.read_bytes()
    assert len(good.splitlines()) > 1
    pairs = results / "synthetic" / "rectified" / "pairs.csv"
    pairs.write_text(pairs.read_text().splitlines()[0] + "\n")
    one_line_error(run_stage_inprocess("align", results, "+method=none", "+aligner=sift", check=False),
                   str(pairs.parent), "truncated or replaced")
    assert csv.read_bytes() == good


def test_masks_from_another_rectify_are_refused(tiny, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    masks = results / "synthetic" / "masks" / "optflow" / "fold0.json"
    doc = json.loads(masks.read_text())
    assert doc["info"]["rectified"] == json.loads((results / "synthetic" / "rectified" / "meta.json").read_text())["identity"]
    doc["info"]["rectified"] = "0123456789abcdef"
    masks.write_text(json.dumps(doc))
    before = tree(results / "synthetic" / "seeds" / "0" / "models")
    one_line_error(run_stage_inprocess("train", results, "+method=optflow", check=False), str(masks), "0123456789abcdef")
    assert tree(results / "synthetic" / "seeds" / "0" / "models") == before


def test_detections_from_another_rectify_are_refused(tiny, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    folder = results / "synthetic" / "seeds" / "0" / "detections" / "optflow"
    (folder / "provenance.json").write_text(json.dumps({"rectified": "feedfacefeedface"}))
    (results / "synthetic" / "seeds" / "0" / "alignment" / "optflow-position.csv").unlink(missing_ok=True)
    proc = run_stage_inprocess("align", results, "+method=optflow", "+aligner=position", check=False)
    one_line_error(proc, str(folder), "feedfacefeedface")
    assert not (results / "synthetic" / "seeds" / "0" / "alignment" / "optflow-position.csv").exists()


# --- artifacts: checkpoints, models, mask and detection files -------------------------------------------------


def one_line_error(proc, *parts: str) -> None:
    """A clean failure (a command line's ``CompletedProcess`` or an in-process ``tiny.StageRun``): exit code 2, no
    traceback, the last line of stderr the one error line with all of ``parts``."""
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    line = last_line(proc.stderr)
    assert line.startswith("error: ") and all(p in line for p in parts), line


def test_corrupt_model_file_names_it_and_keeps_the_detections(tiny, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    model = results / "synthetic" / "seeds" / "0" / "models" / "optflow" / "fold0.pt"
    model.write_bytes(model.read_bytes()[:1000])
    before = tree(results / "synthetic" / "seeds" / "0" / "detections")
    one_line_error(run_stage("infer", results, "+method=optflow", check=False), str(model))  # the command line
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
    one_line_error(run_stage_inprocess("train", results, "+method=optflow", check=False), str(masks), message)
    assert tree(results / "synthetic" / "seeds" / "0" / "models") == before


def test_detections_that_do_not_match_the_images(tiny, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    path = results / "synthetic" / "seeds" / "0" / "detections" / "optflow" / "fold0.json"
    doc = json.loads(path.read_text())
    dropped = sorted(doc)[0]
    del doc[dropped]
    path.write_text(json.dumps(doc))
    (results / "synthetic" / "seeds" / "0" / "alignment" / "optflow-position.csv").unlink(missing_ok=True)
    proc = run_stage_inprocess("align", results, "+method=optflow", "+aligner=position", check=False)
    one_line_error(proc, str(path), "no detections")
    assert not (results / "synthetic" / "seeds" / "0" / "alignment" / "optflow-position.csv").exists()


def test_a_rectified_image_changed_after_rectify_stops_the_stage_that_reads_it(tiny, tmp_path):
    """A rectified image replaced by a resized copy (issue 33) was used without a word, under the identity of the
    original: every stage that reads it now stops in one line naming the image and the command that rebuilds it,
    and what it had written stays as it was."""
    import cv2

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    from landmarks.artifacts.rectified import Rectified

    query = Rectified.open(results / "synthetic" / "rectified").eval_pairs[0].query_id  # every aligner reads it
    image = results / "synthetic" / "rectified" / "images" / f"{query}.png"
    small = cv2.imdecode(np.frombuffer(image.read_bytes(), np.uint8), cv2.IMREAD_COLOR)
    image.write_bytes(cv2.imencode(".png", cv2.resize(small, (small.shape[1] // 2, small.shape[0] // 2)))[1].tobytes())
    alignment = results / "synthetic" / "alignment" / "none-sift.csv"
    before = alignment.read_bytes() if alignment.is_file() else None
    proc = run_stage_inprocess("align", results, "+method=none", "+aligner=sift", check=False)
    one_line_error(proc, str(image), "changed since rectify wrote it", "python -m stages.rectify dataset=synthetic")
    assert (alignment.read_bytes() if alignment.is_file() else None) == before


@pytest.mark.slow  # trains the tiny detector again
def test_corrupt_checkpoint_is_reported_and_training_starts_over(tiny, tmp_path):
    """A checkpoint is a cache of training time: a damaged one is reported in one line and ignored, and the model
    is the same as without it."""
    from stages.cli import resolve_path

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    reference = (tiny / "synthetic" / "seeds" / "0" / "models" / "optflow" / "fold0.pt").read_bytes()
    # the stage names its checkpoint by a hash of its inputs: find it by making one first (interrupting is
    # the test_faults job; here we plant a damaged file under every name the stage could look for)
    folder = resolve_path(_tiny_config(results).train.checkpoints) / "synthetic" / "optflow"
    folder.mkdir(parents=True, exist_ok=True)
    key = _training_key(results)
    planted = folder / f"fold0-{key}.pt"
    planted.write_bytes(b"not a checkpoint")
    proc = run_stage_inprocess("train", results, "+method=optflow")
    assert f"warning: {planted}: unreadable checkpoint" in proc.stderr
    import torch

    got = torch.load(results / "synthetic" / "seeds" / "0" / "models" / "optflow" / "fold0.pt", weights_only=True)
    want = torch.load(tiny / "synthetic" / "seeds" / "0" / "models" / "optflow" / "fold0.pt", weights_only=True)
    assert reference and all(torch.equal(got[k], want[k]) for k in want)
    assert not planted.exists()


def _tiny_config(results: Path):
    from hydra import compose, initialize_config_dir
    from tiny import TINY, results_overrides

    from stages.cli import CONFIG_DIR

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=[*TINY, *results_overrides(results), "+method=optflow"])


def _training_key(results: Path) -> str:
    """The checkpoint key the train stage computes for the tiny world's optflow fold 0."""
    from omegaconf import OmegaConf

    from landmarks.detect.checkpoint import training_key
    from landmarks.detect.train_folds import TrainingSettings

    cfg = _tiny_config(results)
    settings = TrainingSettings.of(OmegaConf.to_container(cfg.train, resolve=True),
                                   OmegaConf.to_container(cfg.model, resolve=True), cfg.seed, cfg.train.checkpoints)
    return training_key(settings.depends_on, results / "synthetic" / "masks" / "optflow" / "fold0.json", 0)


# --- the suggested commands: the run's dataset, method and seed (review of the messages) ----------------------


def folders_world(root: Path) -> list[str]:
    """A folders recording's overrides as the command line gives them (run_stage_inprocess adds the results)."""
    return ["dataset=folders", f"dataset.loader.root={root}", "rectify.width=128", "n_jobs=1"]


@pytest.mark.parametrize("stage", ["train", "infer", "pretrain", "generate_masks"])
def test_the_baseline_method_is_refused_by_the_detector_stages(tmp_path, stage):
    proc = run_stage_inprocess(stage, tmp_path / "results", "+method=none", "pipeline.methods=[optflow,temporal]",
                               check=False)
    assert proc.error == ("error: method 'none' is the baseline (no masks, no detector): pick one of pipeline.methods "
                          "(optflow, temporal), e.g. +method=optflow")


def test_a_missing_rectified_artifact_names_the_dataset_to_rectify(tmp_path):
    import shlex

    results = tmp_path / "results"
    proc = run_stage_inprocess("align", results, "+method=none", "+aligner=sift", world=["dataset=planetarium"],
                               check=False)
    one_line_error(proc, str(results / "planetarium" / "rectified" / "meta.json"),
                   f"run `python -m stages.rectify dataset=planetarium pipeline.results={results}` first")
    assert "dvc repro" not in proc.error
    recording = tmp_path / "my run"  # a recording's results folder is its root's name, no conf/dataset option
    proc = run_stage_inprocess("train", results, "+method=optflow", world=folders_world(recording), check=False)
    one_line_error(proc, str(results / "my_run" / "rectified" / "meta.json"))
    assert shlex.split(proc.error.split("`")[1]) == ["python", "-m", "stages.rectify", "dataset=folders",
                                                     f"dataset.loader.root={recording}", "rectify.width=128",
                                                     f"pipeline.results={results}"]


def test_a_method_outside_the_pipeline_is_named(tmp_path):
    proc = run_stage_inprocess("align", tmp_path / "results", "+method=temporal", "pipeline.methods=[optflow]",
                               check=False)
    assert proc.error == ("error: +method=temporal is not in pipeline.methods (optflow) nor the baseline's method "
                          "(none): pick one of them, or an aligner too (+method=temporal +aligner=...)")


def test_an_aligner_needing_detections_among_the_baselines_names_its_role(tmp_path, earlier_output):
    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    world = folders_world(CORPUS / "base")
    proc = run_stage_inprocess("align", results, "+aligner=template", "pipeline.baselines=[sift,template]",
                               world=world, check=False)
    one_line_error(proc, "aligner 'template' needs detections, but it is in pipeline.baselines",
                   "conf/aligner/template.yaml `role: extra`", "python -m stages.params")
    proc = run_stage_inprocess("align", results, "+method=none", "+aligner=template", world=world, check=False)
    one_line_error(proc, "+method=none is the baseline's method (no detections), but aligner 'template' needs "
                         "detections: pick one of pipeline.methods (")


def test_a_recording_without_ground_truth_is_aligned_and_its_scoring_refused_with_the_cause(tmp_path):
    root = build_case("base", tmp_path / "garden")
    (root / "ground_truth.csv").unlink()
    results = tmp_path / "results"
    world = folders_world(root)
    run_stage_inprocess("rectify", results, world=world)
    meta = json.loads((results / "garden" / "rectified" / "meta.json").read_text())
    assert meta["n_pairs"] == 0 and meta["has_ground_truth"] is False
    aligned = run_stage_inprocess("align", results, "+method=none", "+aligner=sift", world=world)
    assert "none-sift: aligned 0 pairs; no ground truth to score" in aligned.stdout and "nan" not in aligned.stdout
    proc = run_stage_inprocess("score", results, world=world, check=False)
    one_line_error(proc, f"{results / 'garden' / 'rectified'}: no evaluation pairs: the recording has no ground truth "
                         f"({root}/ground_truth.csv), so its alignments cannot be scored; add it "
                         f"(traversal,place,shift_px) and re-run `python -m stages.rectify dataset=folders "
                         f"dataset.loader.root={root}")


def test_report_without_scores_names_the_score_command_of_the_recording(tmp_path, earlier_output):
    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    proc = run_stage_inprocess("report", results, world=folders_world(CORPUS / "base"), check=False)
    one_line_error(proc, f"{results / 'base' / 'scores.json'}: missing; run `python -m stages.score dataset=folders "
                         f"dataset.loader.root={CORPUS / 'base'} rectify.width=128 pipeline.results={results}` first")


def test_scores_of_other_combinations_than_the_aligned_ones_name_scores_json(tmp_path, earlier_output):
    results = tmp_path / "results"
    shutil.copytree(earlier_output, results)
    world = folders_world(CORPUS / "base")
    run_stage_inprocess("align", results, "+method=none", "+aligner=sift", world=world)
    run_stage_inprocess("score", results, "+method=none", "+aligner=sift", world=world)
    scores = results / "base" / "scores.json"
    entry = next(iter(json.loads(scores.read_text()).values()))
    scores.write_text(json.dumps({"none-template": entry}))
    proc = run_stage_inprocess("report", results, "+method=none", "+aligner=sift", world=world, check=False)
    one_line_error(proc, f"{scores}: none of its combinations (none-template) is aligned now (",
                   f"re-run `python -m stages.score dataset=folders dataset.loader.root={CORPUS / 'base'}")
