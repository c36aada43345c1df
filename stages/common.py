"""What every stage shares: the Hydra entry point, the results layout, atomic writes, the one-line error policy."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import hydra
from hydra.errors import InstantiationException
from omegaconf import DictConfig, OmegaConf

from landmarks.data.records import DataError

PROJECT_ROOT = Path(__file__).resolve().parent.parent
CONFIG_PATH = PROJECT_ROOT / "conf"
CONFIG_DIR = str(CONFIG_PATH)  # Hydra wants a string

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
        except (DataError, StageError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(2)
        except InstantiationException as exc:
            # A loader or component built from the config raised: report the cause, not Hydra's wrapper. A bad
            # value in the config (ValueError, TypeError from a constructor) is the user's to fix, also one line.
            cause = exc.__cause__
            if isinstance(cause, (DataError, StageError, ValueError, TypeError)):
                print(f"error: {cause}".splitlines()[0], file=sys.stderr)
                sys.exit(2)
            raise

    @functools.wraps(fn)
    def entry() -> None:
        sys.argv[1:] = _normalise_selection_overrides(sys.argv[1:])
        _hydra_entry()

    return entry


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


def _remove_stale_temporaries(path: Path) -> None:
    """Temporaries a killed writer of ``path`` left behind (SIGKILL skips every cleanup): never valid output."""
    for stale in path.parent.glob(f".{path.name}.*.tmp"):
        if stale.is_dir():
            shutil.rmtree(stale, ignore_errors=True)
        else:
            stale.unlink(missing_ok=True)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write to a temporary file beside ``path``, fsync, then rename: nobody ever sees a partial file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | os.PathLike, obj) -> None:
    write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def write_csv_atomic(path: str | os.PathLike, frame) -> None:
    # Full float precision: results must round-trip exactly (errors recomputed from estimates match to the bit).
    write_text_atomic(path, frame.to_csv(index=False, lineterminator="\n"))


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Build a directory output in a temporary sibling and swap it in only when the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temporaries(path)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    try:
        yield tmp
        if path.exists():
            old = path.with_name(f".{path.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
