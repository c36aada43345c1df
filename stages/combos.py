"""Which (method, aligner) combinations a stage run covers, and their composed configurations.

``pipeline.yaml`` lists the sweep; ``+method=...`` / ``+aligner=...`` on the command line narrow it. A component
that was not picked on the command line is composed from its own group file, so every run of a combination sees
exactly the same parameters, whichever way it was started.
"""

from __future__ import annotations

from dataclasses import dataclass

from hydra import compose
from hydra.core.hydra_config import HydraConfig
from hydra.utils import get_class
from omegaconf import DictConfig


@dataclass(frozen=True)
class Combination:
    method: str
    aligner: str

    @property
    def name(self) -> str:
        return f"{self.method}-{self.aligner}"


def all_combinations(cfg: DictConfig, extras: bool = True) -> list[Combination]:
    """The study's methods x aligners, the baseline, then (``extras``) the extra aligners for every method."""
    p = cfg.pipeline
    combos = [Combination(p.baseline.method, p.baseline.aligner)]
    combos += [Combination(m, a) for m in p.methods for a in p.aligners]
    if extras:
        combos += [Combination(m, a) for m in p.methods for a in p.extra_aligners]
    return combos


def selected_combinations(cfg: DictConfig) -> list[Combination]:
    """Combinations matching the ``+method``/``+aligner`` picks (all of the pipeline's when none is given).

    A pick outside the pipeline's lists (e.g. ``+aligner=sift_study``) is run as given: with the picked method, or
    with the baseline's method when the aligner uses no detections, or else with every mask method.
    """
    method = cfg.method.name if cfg.get("method") else None
    aligner = cfg.aligner.name if cfg.get("aligner") else None
    combos = [c for c in all_combinations(cfg)
              if (method is None or c.method == method) and (aligner is None or c.aligner == aligner)]
    if combos or aligner is None:
        return combos
    if method is not None:
        return [Combination(method, aligner)]
    if not uses_detections(cfg.aligner):
        return [Combination(cfg.pipeline.baseline.method, aligner)]
    return [Combination(m, aligner) for m in cfg.pipeline.methods]


def uses_detections(aligner_cfg: DictConfig) -> bool:
    """The aligner class's own ``uses_detections`` attribute (no second copy of it in the config)."""
    return bool(get_class(aligner_cfg.impl._target_).uses_detections)


def component(cfg: DictConfig, group: str, name: str) -> DictConfig:
    """The composed config of one group option, taken from the command line if picked there."""
    picked = cfg.get(group)
    if picked is not None and picked.name == name:
        return picked
    return compose(config_name="config", overrides=_task_overrides() + [f"+{group}={name}"])[group]


def _task_overrides() -> list[str]:
    """The run's command-line overrides without its method/aligner picks (so composed components see the rest)."""
    if not HydraConfig.initialized():
        return []
    keep = []
    for o in HydraConfig.get().overrides.task:
        key = o.lstrip("+~").split("=", 1)[0]
        if key not in ("method", "aligner"):
            keep.append(o)
    return keep


def selected_methods(cfg: DictConfig) -> list[str]:
    """The mask method picked with ``+method=...``, or every mask method of the pipeline."""
    return [cfg.method.name] if cfg.get("method") else list(cfg.pipeline.methods)
