"""The commands an error line suggests: ``python -m stages.<stage>`` with the arguments that pick the same dataset
(and results folder) as the run that failed, then the stage's own (``+method=``, ``+aligner=``, ``seed=``).

The stages pass in their command line's overrides (``dataset_args``): a recording's results folder is named after
its root folder, which is no ``conf/dataset`` option, so ``dataset=<its name>`` would be refused by Hydra; the
group and the root it was given (``dataset=folders dataset.loader.root=/data/run``) rebuild it. Free of Hydra: the
overrides come in as strings.
"""

from __future__ import annotations

import shlex
from collections.abc import Iterable

# The overrides that decide which dataset a stage reads and where its results are: the dataset group and its
# settings, rectify's (they make the rectified artifact every later stage reads) and the results layout.
DATASET_PREFIXES = ("dataset", "rectify")
RESULTS_PREFIXES = ("pipeline.results", "pipeline.layout")


def _key(override: str) -> str:
    return override.lstrip("+~").split("=", 1)[0]


def _under(key: str, prefixes: Iterable[str]) -> bool:
    return any(key == p or key.startswith(p + ".") for p in prefixes)


def dataset_args(overrides: Iterable[str], dataset: str, own: bool = True) -> str:
    """The arguments of a command line that pick ``dataset`` as the run of ``overrides`` (its command-line
    overrides, e.g. ``stages.cli.task_overrides()``) picked it, shell-quoted: the dataset group (``dataset=<name>``
    where the command line named none: the default group, whose name the dataset has), the overrides of its settings
    and rectify's, and those of the results layout. ``own=False``: another dataset of the pipeline
    (``pipeline.datasets``, a ``conf/dataset`` option), with the run's results layout only."""
    overrides = list(overrides)
    picked = [o for o in overrides if _under(_key(o), DATASET_PREFIXES)] if own else []
    results = [o for o in overrides if _under(_key(o), RESULTS_PREFIXES)]
    if not any(_key(o) == "dataset" for o in picked) and not any(_key(o) == "dataset.name" for o in picked):
        picked.insert(0, f"dataset={dataset}")
    return " ".join(shlex.quote(o) for o in [*picked, *results])


def stage_command(stage: str, dataset: str, *args: str) -> str:
    """``python -m stages.<stage> <dataset arguments> <args>`` (``stage`` with or without ``stages.``)."""
    stage = stage if stage.startswith("stages.") else f"stages.{stage}"
    return " ".join(part for part in (f"python -m {stage}", dataset, *args) if part)


def with_dataset(command: str, dataset: str) -> str:
    """``command`` (``python -m stages.x ...``) with ``dataset``'s arguments where it names no dataset."""
    words = command.split()
    if len(words) < 3 or words[:2] != ["python", "-m"] or any(_key(w) == "dataset" for w in words):
        return command
    return stage_command(words[2], dataset, *words[3:])


def no_detector_line(method: str, methods: Iterable[str]) -> str:
    """The line for a stage of the detector (generate_masks, pretrain, train, infer) run with the baseline's method,
    which has neither masks nor a detector."""
    methods = list(methods)
    example = f", e.g. +method={methods[0]}" if methods else ""
    return (f"method {method!r} is the baseline (no masks, no detector): pick one of pipeline.methods "
            f"({', '.join(methods)}){example}")
