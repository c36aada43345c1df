"""Outputs shared by concurrent runs (issue 15): a temporary belongs to its writer, only a dead writer's are cleaned,
two writers of one output serialize and each publishes a complete one, readers never mix two artifacts, and
permissions follow the umask."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import PROJECT_ROOT

from landmarks.artifacts import ArtifactError
from landmarks.artifacts.atomic import (
    HOST,
    STALE_AGE_S,
    atomic_dir,
    output_lock,
    write_bytes_atomic,
)

CORPUS = PROJECT_ROOT / "tests" / "corpus"
ROUNDS = 40  # rounds of two concurrent atomic_dir writers (each round: two fresh processes); the fast lane runs 5
FILES = 25


def _writer(path: str, writer: int, start, seed: int) -> None:
    start.wait()
    with atomic_dir(path) as out:
        names = []
        for i in range(FILES):
            name = f"f{i:03d}.bin"
            write_bytes_atomic(out / name, f"{writer}:{seed}:{i}\n".encode() * 50)
            names.append(name)
            if i % 5 == 0:
                time.sleep(0.001)  # let the other writer interleave
        (out / "manifest.json").write_text(json.dumps({"writer": writer, "seed": seed, "files": names}))


def _check_published(path: Path, seed: int) -> int:
    manifest = json.loads((path / "manifest.json").read_text())
    assert manifest["seed"] == seed
    files = sorted(p.name for p in path.iterdir() if p.name != "manifest.json")
    assert files == manifest["files"], "the published folder is not the one its manifest describes"
    for name in files:
        assert (path / name).read_bytes() == f"{manifest['writer']}:{seed}:{int(name[1:4])}\n".encode() * 50
    return manifest["writer"]


@pytest.mark.parametrize("rounds", [5, pytest.param(ROUNDS, marks=pytest.mark.slow)])
def test_two_writers_at_once_publish_a_complete_output(tmp_path, rounds):
    """``rounds`` rounds of two processes building one atomic_dir at the same moment: every round publishes a
    complete, consistent folder of one writer, and leaves no temporary behind."""
    ctx = mp.get_context("fork")
    target = tmp_path / "out" / "rectified"
    winners = []
    for seed in range(rounds):
        start = ctx.Barrier(2)
        procs = [ctx.Process(target=_writer, args=(str(target), w, start, seed)) for w in (0, 1)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(60)
        assert [p.exitcode for p in procs] == [0, 0], f"round {seed}: a writer failed"
        winners.append(_check_published(target, seed))
        leftovers = [p.name for p in target.parent.iterdir() if p.name not in ("rectified", ".rectified.lock")]
        assert not leftovers, f"round {seed}: temporaries left behind: {leftovers}"
    assert set(winners) <= {0, 1}


def test_a_live_writers_temporary_is_kept_a_dead_ones_removed(tmp_path):
    target = tmp_path / "rectified"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid = int(dead.stdout)
    live = tmp_path / f".rectified.{HOST}.{os.getppid()}.abcd.tmp"
    gone = tmp_path / f".rectified.{HOST}.{dead_pid}.abcd.tmp"
    remote_new = tmp_path / ".rectified.otherhost.12.abcd.tmp"
    remote_old = tmp_path / ".rectified.otherhost.13.abcd.tmp"
    legacy = tmp_path / ".rectified.x7f3k.tmp"  # the old naming: no owner recorded
    stray_old = tmp_path / ".rectified.old"  # a killed swap's leftover
    for folder in (live, gone, remote_new, remote_old, legacy, stray_old):
        (folder / "images").mkdir(parents=True)
        (folder / "images" / "a.png").write_bytes(b"x")
    old = time.time() - STALE_AGE_S - 60
    os.utime(remote_old, (old, old))
    with atomic_dir(target) as out:
        (out / "meta.json").write_text("{}")
    assert live.is_dir() and remote_new.is_dir(), "a writer that may still run lost its temporary"
    assert not gone.exists() and not remote_old.exists() and not legacy.exists() and not stray_old.exists()
    assert (target / "meta.json").is_file()


def test_a_second_writer_waits_or_fails_in_one_line(tmp_path):
    target = tmp_path / "rectified"
    with output_lock(target):
        ctx = mp.get_context("fork")
        queue = ctx.Queue()

        def try_lock():
            try:
                with output_lock(target, wait_s=0.3):
                    queue.put("got it")
            except ArtifactError as exc:
                queue.put(f"error: {exc}")

        p = ctx.Process(target=try_lock)
        p.start()
        p.join(30)
        message = queue.get(timeout=5)
    assert message.startswith("error: ") and "another run is writing it" in message and str(target) in message
    assert "\n" not in message
    with output_lock(target, wait_s=0.3):  # released: free again
        pass


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_permissions_follow_the_umask(tmp_path, umask):
    previous = os.umask(umask)
    try:
        write_bytes_atomic(tmp_path / "a.txt", b"x")
        with atomic_dir(tmp_path / "folder") as out:
            write_bytes_atomic(out / "b.txt", b"y")
    finally:
        os.umask(previous)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~umask
    assert (tmp_path / "folder").stat().st_mode & 0o777 == 0o777 & ~umask
    assert (tmp_path / "folder" / "b.txt").stat().st_mode & 0o777 == 0o666 & ~umask


CONCURRENT_RECTIFY_ROUNDS = 3


def test_two_rectify_runs_into_one_results_folder(tmp_path):
    """The issue's failure: two `stages.rectify` at once into one results folder. Both succeed (the second waits
    for the first), and what is published is complete: every image, the identity its meta.json records."""
    import hashlib

    from landmarks.artifacts.rectified import (
        Rectified,
        rectified_identity,
        tables_digest,
    )

    results = tmp_path / "results"
    cmd = [sys.executable, "-m", "stages.rectify", "dataset=folders", f"dataset.loader.root={CORPUS / 'base'}",
           f"pipeline.results={results}", "rectify.width=128", "n_jobs=1"]
    for round_ in range(CONCURRENT_RECTIFY_ROUNDS):
        procs = [subprocess.Popen(cmd, cwd=PROJECT_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for _ in range(2)]
        outs = [p.communicate(timeout=300) for p in procs]
        assert [p.returncode for p in procs] == [0, 0], f"round {round_}: {outs[0][1][-800:]} {outs[1][1][-800:]}"
        rect = Rectified.open(results / "base" / "rectified")
        images = sorted(p.stem for p in (rect.root / "images").iterdir())
        assert images == sorted(r.image_id for r in rect.records) and len(images) == 9
        digests = {i: hashlib.sha256(rect.image_path(i).read_bytes()).hexdigest() for i in images}
        meta = rect.meta
        params = {"width": 128, "height": None, "pyramid_levels": meta["pyramid_levels"],
                  "size": meta["working_size"], "calibration": None}
        assert rectified_identity(tables_digest(rect.root), digests, params) == rect.identity
        assert sorted(p.name for p in (results / "base").iterdir()) == [".rectified.lock", "rectified"]


@pytest.mark.parametrize("value", ["abc", "-5", "nan", "inf", "1e999"])
def test_an_unparseable_lock_wait_is_one_line_from_the_stage(tmp_path, value):
    """LANDMARKS_LOCK_WAIT_S is read when a lock is taken: a bad value stops the stage in one line naming it (it
    raised a traceback at import before), and nothing is written."""
    results = tmp_path / "results"
    cmd = [sys.executable, "-m", "stages.rectify", "dataset=folders", f"dataset.loader.root={CORPUS / 'base'}",
           f"pipeline.results={results}", "rectify.width=128", "n_jobs=1"]
    env = {**os.environ, "LANDMARKS_LOCK_WAIT_S": value}
    proc = subprocess.run(cmd, cwd=PROJECT_ROOT, capture_output=True, text=True, env=env, check=False)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith(f"error: LANDMARKS_LOCK_WAIT_S='{value}': must be a number of seconds >= 0"), line
    assert not results.exists() or not any(results.rglob("meta.json"))


@pytest.mark.parametrize(("value", "seconds"), [(None, 6 * 3600.0), ("", 6 * 3600.0), ("0", 0.0), ("2.5", 2.5)])
def test_the_lock_wait_is_read_from_the_environment(monkeypatch, value, seconds):
    from landmarks.artifacts.atomic import lock_wait_s

    if value is None:
        monkeypatch.delenv("LANDMARKS_LOCK_WAIT_S", raising=False)
    else:
        monkeypatch.setenv("LANDMARKS_LOCK_WAIT_S", value)
    assert lock_wait_s() == seconds
