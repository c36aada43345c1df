"""What produced a result: the configuration's hash and the code's git revision (for report headers)."""

from __future__ import annotations

import hashlib
import json
import subprocess

from omegaconf import DictConfig, OmegaConf

from stages.common import PROJECT_ROOT


def params_hash(cfg: DictConfig) -> str:
    """sha256 of the composed, resolved configuration (minus Hydra's own settings), first 12 hex digits."""
    text = json.dumps(OmegaConf.to_container(cfg, resolve=True), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def git_revision() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=PROJECT_ROOT, capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PROJECT_ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("+uncommitted" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
