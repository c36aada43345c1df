"""What every stage shares: the Hydra entry point, the results layout, atomic writes, the one-line error policy."""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import fcntl
import functools
import json
import os
import re
import secrets
import shutil
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import hydra
from hydra.errors import InstantiationException
from omegaconf import DictConfig, OmegaConf

from landmarks.data.records import DataError, dataset_name_of

PROJECT_ROOT = Path(__file__).resolve().parent.parent
CONFIG_PATH = PROJECT_ROOT / "conf"
CONFIG_DIR = str(CONFIG_PATH)  # Hydra wants a string

# `${root_name:<path>}`: a recording's default name, its root folder's name (conf/dataset/folders.yaml).
OmegaConf.register_new_resolver("root_name", lambda root: dataset_name_of(str(root)), replace=True)

# Groups chosen per run rather than by the defaults list; `method=x` is accepted as shorthand for `+method=x`.
SELECTION_GROUPS = ("method", "aligner")


class StageError(RuntimeError):
    """A stage cannot run (missing upstream artifact, bad configuration). One-line message, exit code 2."""


# Hydra's flags that take no value: argparse accepts them only before the first override, so
# `python -m stages.align dataset=x -m +aligner=a,b` would fail; they are moved to the front.
_VALUELESS_FLAGS = {"-m", "--multirun", "--run", "-r", "--resolve", "--help", "-h", "--hydra-help", "--version"}


def _normalise_selection_overrides(argv: list[str]) -> list[str]:
    flags = [arg for arg in argv if arg in _VALUELESS_FLAGS]
    out = []
    for arg in argv:
        if arg in _VALUELESS_FLAGS:
            continue
        key = arg.split("=", 1)[0]
        out.append("+" + arg if "=" in arg and key in SELECTION_GROUPS else arg)
    return flags + out


def stage_main(fn: Callable[[DictConfig], None]) -> Callable[[], None]:
    """Wrap ``fn(cfg)`` as a Hydra app over ``conf/config.yaml``; bad input ends with one line on stderr."""

    @hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
    def _hydra_entry(cfg: DictConfig) -> None:
        try:
            fn(cfg)
        except (DataError, StageError, OSError, InstantiationException) as exc:
            line = error_line(exc)
            if line is None:
                raise
            print(line, file=sys.stderr)
            sys.exit(2)

    @functools.wraps(fn)
    def entry() -> None:
        sys.argv[1:] = _normalise_selection_overrides(sys.argv[1:])
        _hydra_entry()

    return entry


def error_line(exc: BaseException) -> str | None:
    """The one line a stage prints for ``exc`` (exit code 2), or None for a bug (a traceback is right then)."""
    if isinstance(exc, (DataError, StageError)):
        return f"error: {exc}".splitlines()[0]
    if isinstance(exc, OSError):
        # The environment, not the code: a results path that is a file, a read-only folder, a full disk.
        return f"error: {os_error_line(exc)}"
    if isinstance(exc, InstantiationException):
        # A loader or component built from the config raised: report the cause, not Hydra's wrapper. A bad
        # value in the config (ValueError, TypeError from a constructor) is the user's to fix, also one line.
        cause = exc.__cause__
        if isinstance(cause, (DataError, StageError, ValueError, TypeError)):
            return f"error: {cause}".splitlines()[0]
        if isinstance(cause, OSError):
            return f"error: {os_error_line(cause)}"
    return None


def os_error_line(exc: OSError) -> str:
    """One line for a failed filesystem operation: the path(s), then the system's words for the problem."""
    names = " -> ".join(str(n) for n in (exc.filename, exc.filename2) if n is not None)
    words = exc.strerror or str(exc)
    hint = {errno.ENOSPC: "; free some space and re-run (earlier outputs are untouched)",
            errno.EROFS: "; pick a writable pipeline.results", errno.EACCES: "; pick a writable pipeline.results",
            errno.ENOTDIR: "; a file is in the way of a results folder"}.get(exc.errno, "")
    return f"{names}: {words}{hint}" if names else f"{words}{hint}"


def resolve_path(path: str | os.PathLike) -> Path:
    """Relative paths in the configuration are taken from the project root, wherever a stage is started."""
    path = Path(os.path.expanduser(str(path)))
    return path if path.is_absolute() else PROJECT_ROOT / path


@dataclass(frozen=True)
class Layout:
    """The results layout of one dataset, from ``pipeline.results`` and ``pipeline.layout`` (also read by dvc.yaml).

    What depends on the training seed (models, training curves, detections, the landmark combinations' alignments)
    lives under ``<dataset>/seeds/<seed>/``; the seed-independent rest (rectified images, masks, the baseline's
    alignment, scores and reports over every seed) directly under ``<dataset>/``. ``seed`` is the run's ``cfg.seed``
    unless given; :meth:`for_seed` gives another seed's layout.
    """

    root: Path
    names: dict
    seed: int
    baseline_method: str

    @classmethod
    def of(cls, cfg: DictConfig, dataset: str | None = None, seed: int | None = None) -> "Layout":
        dataset = dataset or cfg.dataset.name
        root = resolve_path(cfg.pipeline.results) / dataset
        seed = cfg.seed if seed is None else seed
        return cls(root, OmegaConf.to_container(cfg.pipeline.layout, resolve=True), int(seed),
                   str(cfg.pipeline.baseline.method))

    def __getattr__(self, key: str) -> Path:
        try:
            return self.root / self.names[key]
        except KeyError:
            raise AttributeError(key) from None

    def for_seed(self, seed: int) -> "Layout":
        return dataclasses.replace(self, seed=int(seed))

    @property
    def seed_root(self) -> Path:
        return self.root / self.names["seeds"] / str(self.seed)

    def masks_of(self, method: str) -> Path:
        return self.masks / method

    def model_of(self, method: str) -> Path:
        return self.seed_root / self.names["models"] / method

    def training_of(self, method: str) -> Path:
        return self.seed_root / self.names["training"] / method

    def detections_of(self, method: str) -> Path:
        return self.seed_root / self.names["detections"] / method

    def alignment_csv(self, method: str, aligner: str) -> Path:
        """The baseline method's alignments use no detections, so no seed: they stay under ``<dataset>/``."""
        base = self.root if method == self.baseline_method else self.seed_root
        return base / self.names["alignment"] / f"{method}-{aligner}.csv"


def require(path: Path, produced_by: str) -> Path:
    if not path.exists():
        raise StageError(f"{path}: missing; run `{produced_by}` first (or `dvc repro`)")
    return path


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


LOCK_WAIT_S = float(os.environ.get("LANDMARKS_LOCK_WAIT_S", 6 * 3600))


@contextlib.contextmanager
def output_lock(path: str | os.PathLike, wait_s: float | None = None) -> Iterator[None]:
    """Hold ``.<name>.lock`` beside ``path`` (an exclusive ``flock``) while the block runs: two runs writing one output
    serialize, the second waiting for the first (at most ``wait_s``, default ``LANDMARKS_LOCK_WAIT_S``, then one line)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = path.with_name(f".{path.name}.lock")
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        deadline = time.monotonic() + (LOCK_WAIT_S if wait_s is None else wait_s)
        told = False
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise StageError(f"{path}: another run is writing it (lock {lock} held); try again when it ends") from None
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
