"""The navigate stage's per-drive cache: each combination's drive, stored under the digest of everything it depends on.

A navigation run is one drive per combination, each a function of the world, the settings, its own sensor and its
latency alone (``experiment.Drive``). When one aligner's setting changes, only the drives of the combinations that
use it have new inputs; the others are read back from here instead of driven again. The caller names the inputs
and hashes them (``landmarks.artifacts.settings.settings_hash``), so this module knows nothing of the
configuration. A file that cannot be read, or that holds another key, is a miss: the drive is driven again and the
file replaced. Files are written atomically, and two runs
that share the folder write the same drive under one key.
"""

from __future__ import annotations

import importlib.metadata
import pickle
from dataclasses import dataclass
from pathlib import Path

from landmarks.artifacts.atomic import write_bytes_atomic
from landmarks.navigation.experiment import Drive

# The libraries a drive's numbers come from: another version may move a trajectory (rendering, SIFT, the network)
LIBRARIES = ("numpy", "pandas", "scipy", "torch", "torchvision", "kornia", "pycocotools")


def library_versions() -> dict[str, str | None]:
    """The installed version of each of ``LIBRARIES`` (None where absent) and OpenCV's own."""
    import cv2

    versions: dict[str, str | None] = {"opencv": cv2.__version__}
    for name in LIBRARIES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


@dataclass(frozen=True)
class DriveCache:
    """Drives under ``root``, one file per combination and key: ``<name>-<key>.pkl``."""

    root: Path

    def path(self, name: str, key: str) -> Path:
        return self.root / f"{name}-{key}.pkl"

    def load(self, name: str, key: str) -> Drive | None:
        """The drive stored for ``name`` under ``key``, or None (absent, unreadable, or of another key)."""
        try:
            stored = pickle.loads(self.path(name, key).read_bytes())
        # absent, truncated, or pickled from classes that have changed since: unpickling raises almost anything
        # then (KeyError, NotImplementedError, RecursionError, ...), and every one is a miss, never an error
        except Exception:  # noqa: BLE001
            return None
        if not isinstance(stored, dict) or stored.get("key") != key or not isinstance(stored.get("drive"), Drive):
            return None
        return stored["drive"] if stored["drive"].name == name else None

    def save(self, drive: Drive, key: str) -> None:
        write_bytes_atomic(self.path(drive.name, key), pickle.dumps({"key": key, "drive": drive}, protocol=5))
