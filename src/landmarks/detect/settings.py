"""The ranges of the training settings, one rule each: ``fit``, ``StepGuard`` and ``split_train_val`` check them,
and the stages check the same rules when the config is composed (``stages.cli.check_config``, which names the conf
key ``train.<name>``), so a range is written once. Values themselves are conf/train.yaml's."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

LR_SCHEDULES = ("step", "cosine")
# What ``metrics.mean_average_precision`` reports, and so what early stopping can watch (torch-free here: every
# stage checks these rules when it starts).
METRIC_NAMES = ("bbox_map", "bbox_map_50", "segm_map", "segm_map_50")


def is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class Rule:
    """``ok(value)``: whether a value is allowed; ``what``: the rule in words; ``example``: one allowed value."""

    ok: Callable[[object], bool]
    what: str
    example: object


def _int_at_least(low: int) -> Rule:
    return Rule(lambda v: is_int(v) and v >= low, f"an integer >= {low}", max(low, 2))


TRAINING_RULES: dict[str, Rule] = {
    "epochs": _int_at_least(1),
    "batch_size": _int_at_least(1),
    "lr": Rule(lambda v: is_number(v) and v > 0, "a number > 0", 0.01),
    "warmup_iters": _int_at_least(0),
    "lr_schedule": Rule(lambda v: v in LR_SCHEDULES, f"one of {', '.join(LR_SCHEDULES)}", "cosine"),
    "early_stop_patience": _int_at_least(0),
    "early_stop_metric": Rule(lambda v: v in METRIC_NAMES, f"one of {', '.join(METRIC_NAMES)}", "segm_map"),
    "val_fraction": Rule(lambda v: is_number(v) and 0 <= v < 1, "a number in [0, 1)", 0.2),
    "grad_clip_norm": Rule(lambda v: is_number(v) and v >= 0, "a number >= 0 (0: off)", 100),
    "spike_factor": Rule(lambda v: is_number(v) and (v == 0 or v > 1), "0 (off) or a number > 1", 5),
    "spike_window": _int_at_least(1),
    "max_skipped_steps": _int_at_least(0),
}


def check_training_settings(**settings) -> None:
    """Raise ``ValueError`` naming the first setting (of ``TRAINING_RULES``) whose value breaks its rule."""
    for name, value in settings.items():
        rule = TRAINING_RULES[name]
        if not rule.ok(value):
            raise ValueError(f"{name} must be {rule.what}, got {value!r}")
