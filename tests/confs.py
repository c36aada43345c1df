"""Components as the stages build them: composed from conf/ (interpolations resolved) and instantiated."""

from __future__ import annotations

from functools import lru_cache

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import instantiate
from omegaconf import DictConfig

from stages.cli import CONFIG_DIR


@lru_cache(maxsize=None)
def composed(*overrides: str) -> DictConfig:
    """The stages' config with ``overrides`` (e.g. ``"+aligner=sift_study"``); cached, so treat it as read-only."""
    if GlobalHydra.instance().is_initialized():
        return compose(config_name="config", overrides=list(overrides))
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def component(group: str, name: str, *overrides: str):
    """The object ``conf/<group>/<name>.yaml``'s ``impl`` instantiates (e.g. ``component("aligner", "sift_study")``)."""
    return instantiate(composed(f"+{group}={name}", *overrides)[group].impl, _convert_="all")


GUARD_KEYS = ("grad_clip_norm", "spike_factor", "spike_window", "max_skipped_steps")


def step_guards() -> dict:
    """conf/train.yaml's step guards (``fit``'s grad_clip_norm, spike_factor, spike_window, max_skipped_steps)."""
    train = composed().train
    return {k: train[k] for k in GUARD_KEYS}
