"""Atomic outputs: a file or folder is written beside its final name and renamed into place, under a lock.

Nobody ever reads a half-written artifact, two runs writing one output serialize, and what a killed writer left
behind is cleaned up by the next one (never a live writer's).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import secrets
import shutil
import socket
import sys
import time
from pathlib import Path
from typing import Iterator

from landmarks.artifacts.errors import ArtifactError

# Temporaries belong to their writer: ``.<name>.<host>.<pid>.<random>.tmp``. Only a dead writer's are removed: on
# this host, one whose process is gone; on another host (a shared cluster filesystem), one older than STALE_AGE_S.
HOST = re.sub(r"[^A-Za-z0-9_-]", "_", socket.gethostname()) or "host"
STALE_AGE_S = 24 * 3600.0


def _owner_alive(name: str, prefix: str) -> bool:
    """Whether the writer named in the temporary ``name`` (``<prefix><host>.<pid>.<random>.tmp``) may still run."""
    parts = name[len(prefix):].split(".")
    if len(parts) < 3 or not parts[1].isdigit():
        return False  # the old naming (no owner recorded) or a leftover ``.old``: nobody owns it
    host, pid = parts[0], int(parts[1])
    if host != HOST:
        return None  # unknown: decided by age
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale_temporaries(path: Path) -> None:
    """Temporaries a killed writer of ``path`` left behind (SIGKILL skips every cleanup): never valid output. A live
    writer's temporary is left alone, whoever it is."""
    prefix = f".{path.name}."
    try:
        with os.scandir(path.parent) as entries:  # one listing (a folder of many images is listed once per write)
            found = [Path(e.path) for e in entries
                     if e.name.startswith(prefix) and (e.name.endswith(".tmp") or e.name == f"{prefix}old")]
    except FileNotFoundError:
        return
    for stale in found:
        alive = _owner_alive(stale.name, prefix)
        if alive is None:
            try:
                alive = time.time() - stale.lstat().st_mtime < STALE_AGE_S
            except FileNotFoundError:
                continue
        if alive:
            continue
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                stale.unlink()


def _temporary_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{HOST}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write to a temporary file beside ``path``, fsync, then rename: nobody ever sees a partial file. The file's
    permissions follow the umask (as ``open`` would), not tempfile's private 0600."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temporaries(path)
    tmp = _temporary_name(path)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | os.PathLike, obj) -> None:
    write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def write_csv_atomic(path: str | os.PathLike, frame) -> None:
    # Full float precision: results must round-trip exactly (errors recomputed from estimates match to the bit).
    write_text_atomic(path, frame.to_csv(index=False, lineterminator="\n"))


LOCK_WAIT_ENV, DEFAULT_LOCK_WAIT_S = "LANDMARKS_LOCK_WAIT_S", 6 * 3600.0


def lock_wait_s() -> float:
    """How long a run waits for another writer's lock: ``LANDMARKS_LOCK_WAIT_S`` seconds (6 h when unset). Read when
    a lock is taken, so a bad value is one line (``ArtifactError``) from the stage, not a traceback at import."""
    text = os.environ.get(LOCK_WAIT_ENV)
    if text is None or text.strip() == "":
        return DEFAULT_LOCK_WAIT_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value >= 0 or value == float("inf"):
        raise ArtifactError(f"{LOCK_WAIT_ENV}={text!r}: must be a number of seconds >= 0, e.g. "
                            f"{LOCK_WAIT_ENV}=600 (unset: {DEFAULT_LOCK_WAIT_S:g})")
    return value


@contextlib.contextmanager
def output_lock(path: str | os.PathLike, wait_s: float | None = None) -> Iterator[None]:
    """Hold ``.<name>.lock`` beside ``path`` (an exclusive ``flock``) while the block runs: two runs writing one output
    serialize, the second waiting for the first (at most ``wait_s``, default ``LANDMARKS_LOCK_WAIT_S``, then one line)."""
    path = Path(path)
    wait_s = lock_wait_s() if wait_s is None else wait_s
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = path.with_name(f".{path.name}.lock")
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        deadline = time.monotonic() + wait_s
        told = False
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise ArtifactError(f"{path}: another run is writing it (lock {lock} held); try again when it ends") from None
                if not told:
                    print(f"note: {path}: another run is writing it; waiting for it to finish", file=sys.stderr)
                    told = True
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)  # releases the lock


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Build a directory output in a temporary sibling and swap it in only when the block succeeds.

    The temporary is the writer's own (host and pid in its name, never removed while the writer lives), and the
    whole build holds :func:`output_lock`, so two runs into one folder serialize and each publishes a complete
    output. A leftover of a killed swap (``.<name>.old`` or the like) is removed, never an obstacle."""
    path = Path(path)
    with output_lock(path):
        _remove_stale_temporaries(path)
        tmp = _temporary_name(path)
        os.mkdir(tmp, 0o777)  # permissions follow the umask, not mkdtemp's private 0700
        try:
            yield tmp
            if path.exists():
                old = _temporary_name(path)
                os.replace(path, old)
                os.replace(tmp, path)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(tmp, path)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
