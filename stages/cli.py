"""The stages' Hydra glue (not a stage): the entry point and the same composition in this process (``compose_config``,
for scripts), the one-line error policy, the results layout of a composed config, which combinations a run covers,
and what produced a result (commit, config hash).

Everything else a stage needs is in the ``landmarks`` library; no stage imports another stage.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import os
import subprocess
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Callable

import hydra
import hydra.utils
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import InstantiationException
from hydra.utils import get_class
from omegaconf import DictConfig, ListConfig, OmegaConf, open_dict

from landmarks.artifacts import Combination, Layout
from landmarks.artifacts.settings import settings_hash
from landmarks.data.records import DataError, dataset_name_of
from landmarks.detect.settings import TRAINING_RULES, is_int

PROJECT_ROOT = Path(__file__).resolve().parent.parent
CONFIG_PATH = PROJECT_ROOT / "conf"
CONFIG_DIR = str(CONFIG_PATH)  # Hydra wants a string

# `${root_name:<path>}`: a recording's default name, its root folder's name (conf/dataset/folders.yaml).
OmegaConf.register_new_resolver("root_name", lambda root: dataset_name_of(str(root)), replace=True)

# Groups chosen per run rather than by the defaults list; `method=x` is accepted as shorthand for `+method=x`.
SELECTION_GROUPS = ("method", "aligner")


class StageError(RuntimeError):
    """A stage cannot run with this configuration. One-line message, exit code 2 (as a library ``DataError``)."""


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


def _run_by_this_projects_dvc() -> bool:
    """DVC sets DVC_ROOT for a stage's command: the check concerns this project's pipeline only (not a stage run by
    hand, which reads conf/ alone, nor another DVC project that calls the stages, e.g. the tests' scratch ones)."""
    root = os.environ.get("DVC_ROOT")
    return bool(root) and Path(root).resolve() == PROJECT_ROOT


def stage_main(fn: Callable[[DictConfig], None]) -> Callable[[], None]:
    """Wrap ``fn(cfg)`` as a Hydra app over ``conf/config.yaml``; bad input ends with one line on stderr."""

    @hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
    def _hydra_entry(cfg: DictConfig) -> None:
        try:
            line = handled_error(lambda: run_checked(fn, cfg))
        except KeyboardInterrupt:
            # Every output is written atomically: an interrupted one leaves nothing half-written.
            print("interrupted: nothing half-written is left; finished outputs and training checkpoints are kept, "
                  "and the same command resumes from them", file=sys.stderr)
            sys.exit(130)
        if line is not None:
            print(line, file=sys.stderr)
            sys.exit(2)

    @functools.wraps(fn)
    def entry() -> None:
        if _run_by_this_projects_dvc():
            # DVC runs this stage on params.yaml's record of conf/: stop if conf/ has moved on since.
            from stages.roster import params_staleness  # it imports this module

            problem = params_staleness()
            if problem:
                print(f"error: {problem}", file=sys.stderr)
                sys.exit(2)
        sys.argv[1:] = _normalise_selection_overrides(sys.argv[1:])
        _hydra_entry()

    return entry


@contextlib.contextmanager
def compose_config(overrides: Sequence[str] = (), check: bool = True) -> Iterator[DictConfig]:
    """``with compose_config(["dataset=planetarium", "+aligner=sift"]) as cfg``: the configuration that
    ``python -m stages.<name> <overrides>`` hands its stage, composed in this process (scripts that print figures,
    e.g. ``benchmarks/``, use it; the stages themselves keep ``stage_main``).

    As on the command line: ``method=x`` / ``aligner=x`` are read as ``+method=x`` / ``+aligner=x``; Hydra's own config
    is registered (``HydraConfig``), so that ``component`` composes another method or aligner with these overrides;
    with ``check``, the config is checked as a stage's is (``check_config``: ``StageError``, one line). Inside the block
    Hydra is initialised on conf/ (``component`` and ``compose`` work there); afterwards Hydra's global state is as it
    was. Only overrides, not Hydra's flags (``-m`` and the like): a multirun is the stages' own.
    """
    overrides = [str(o) for o in overrides]
    flags = [o for o in overrides if o.startswith("-")]
    if flags:
        raise ValueError(f"{flags[0]}: compose_config takes Hydra overrides (key=value), not Hydra's flags")
    saved = HydraConfig.instance().cfg
    outer = GlobalHydra.instance().hydra  # a composition (or an in-process stage run) this one is nested in
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            cfg = compose(config_name="config", overrides=_normalise_selection_overrides(overrides),
                          return_hydra_config=True)
            HydraConfig.instance().set_config(cfg)
            with open_dict(cfg):
                del cfg["hydra"]
            if check:
                check_config(cfg)
            yield cfg
    finally:
        HydraConfig.instance().cfg = saved
        GlobalHydra.instance().clear()
        if outer is not None:
            GlobalHydra.instance().initialize(outer)


# Stage-level keys checked when the config is composed (issue 33): the key, a test of its value, what it must be,
# and an example of a good value. conf/ stays the one source of the values themselves; the training settings' rules
# are the library's (``landmarks.detect.settings``), which fit checks too.
def _seed_list(v) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(is_int(x) and x >= 0 for x in v) and len(set(v)) == len(v)


CHECKED_KEYS = (
    ("seed", lambda v: is_int(v) and v >= 0, "an integer >= 0", "seed=1"),
    ("n_jobs", lambda v: is_int(v) and v != 0, "a non-zero integer (-1: every core)", "n_jobs=2"),
    ("pipeline.seeds", _seed_list, "a non-empty list of distinct integers >= 0", "pipeline.seeds=[0,1,2]"),
    ("train.threads", lambda v: is_int(v) and v >= 1, "an integer >= 1", "train.threads=2"),
    ("infer.threads", lambda v: is_int(v) and v >= 1, "an integer >= 1", "infer.threads=2"),
    *((f"train.{name}", rule.ok, rule.what, f"train.{name}={rule.example}") for name, rule in TRAINING_RULES.items()),
)


def check_config(cfg: DictConfig) -> None:
    """One line (``StageError``) for the first mandatory value left unset (``???``) or stage-level value of the
    wrong type or range (``CHECKED_KEYS``), naming the key, the value and an example of a good one."""
    missing = sorted(missing_keys(OmegaConf.to_container(cfg, resolve=False, throw_on_missing=False)))
    if missing:
        key = missing[0]
        raise StageError(f"{key} is not set: give it on the command line, e.g. {key}=/path/to/your/recording"
                         if key.endswith(".root") else f"{key} is not set: give it on the command line ({key}=...)")
    for key, ok, what, example in CHECKED_KEYS:
        node = OmegaConf.select(cfg, key, throw_on_missing=False)
        value = OmegaConf.to_container(node, resolve=True) if isinstance(node, (DictConfig, ListConfig)) else node
        if node is not None and not ok(value):
            raise StageError(f"{key}={value!r}: must be {what}, e.g. {example}")
    check_names(cfg)


def plain_name(name, dash_ok: bool = True) -> bool:
    """One folder or file name that stays where it is put: no separator, not '.' or '..', nothing hidden."""
    return (isinstance(name, str) and name not in ("", ".", "..") and not name.startswith(".")
            and not any(c in name for c in "/\\\0") and (dash_ok or "-" not in name))


def check_names(cfg: DictConfig) -> None:
    """Names the results layout joins into paths stay inside ``pipeline.results``: the dataset's name (and every
    name in ``pipeline.datasets``) and each ``pipeline.layout`` entry are plain names; method and aligner names
    also hold no '-' (it joins them in a combination's file name). One line naming the key and the value."""
    p = cfg.pipeline
    named = [("dataset.name", cfg.dataset.name, True)]
    named += [(f"pipeline.datasets[{i}]", d, True) for i, d in enumerate(p.get("datasets") or [])]
    named += [(f"pipeline.layout.{k}", v, True) for k, v in OmegaConf.to_container(p.layout, resolve=True).items()]
    for key in ("methods", "aligners", "extra_aligners", "baselines"):
        named += [(f"pipeline.{key}[{i}]", n, False) for i, n in enumerate(p.get(key) or [])]
    named += [(f"pipeline.baseline.{k}", p.baseline[k], False) for k in ("method", "aligner")]
    named += [(f"{group}.name", cfg[group].name, False) for group in SELECTION_GROUPS if cfg.get(group) is not None]
    for key, name, dash_ok in named:
        if not plain_name(name, dash_ok):
            rule = "a plain folder name" if dash_ok else "a plain name without '-'"
            why = ("so that the results stay inside pipeline.results" if dash_ok else
                   "so that the results stay inside pipeline.results, and '-' joins a method and an aligner in a "
                   "combination's file name")
            raise StageError(f"{key}={name!r}: must be {rule} (no path separator, not '.' or '..', not hidden), {why}")


def missing_keys(node, prefix: str = "") -> list[str]:
    """Dotted keys whose value is ``???`` in a plain (unresolved) container: what a run must be given."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    out = []
    for key, value in items:
        out += [f"{prefix}{key}"] if value == "???" else missing_keys(value, f"{prefix}{key}.")
    return out


def run_checked(fn: Callable[[DictConfig], None], cfg: DictConfig) -> None:
    """``fn(cfg)`` after ``check_config``: what the command line runs, and the tests' in-process runs."""
    check_config(cfg)
    fn(cfg)


def handled_error(call: Callable[[], None]) -> str | None:
    """Run ``call``: None when it succeeds, the one line of a handled error (bad input, ``error_line``) when it
    fails so; anything else (a bug) propagates with its traceback. The stages and the tests' in-process runs share it."""
    try:
        call()
    except Exception as exc:
        line = error_line(exc)
        if line is None:
            raise
        return line
    return None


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
            errno.EROFS: "; pick a writable pipeline.results",
            # a read can be refused too (an input, weights/): the path says which
            errno.EACCES: "; check its permissions (for outputs, pick a writable pipeline.results)",
            errno.ENOTDIR: "; a file is in the way of a results folder"}.get(exc.errno, "")
    return f"{names}: {words}{hint}" if names else f"{words}{hint}"


def resolve_path(path: str | os.PathLike) -> Path:
    """Relative paths in the configuration are taken from the project root, wherever a stage is started."""
    path = Path(os.path.expanduser(str(path)))
    return path if path.is_absolute() else PROJECT_ROOT / path


def layout_of(cfg: DictConfig, dataset: str | None = None, seed: int | None = None) -> Layout:
    """The results layout of ``dataset`` (default: the run's) for ``seed`` (default: the run's ``cfg.seed``)."""
    dataset = dataset or cfg.dataset.name
    seed = cfg.seed if seed is None else seed
    return Layout(resolve_path(cfg.pipeline.results) / dataset, OmegaConf.to_container(cfg.pipeline.layout, resolve=True),
                  int(seed), str(cfg.pipeline.baseline.method))


# Which combinations a run covers: ``pipeline.yaml`` lists the sweep; ``+method=...`` / ``+aligner=...`` narrow it.
# A component not picked on the command line is composed from its own group file, so every run of a combination
# sees exactly the same parameters, whichever way it was started.

def all_combinations(cfg: DictConfig, extras: bool = True) -> list[Combination]:
    """The baselines (the strongest first), the study's methods x aligners, then (``extras``) the extra aligners
    for every method."""
    p = cfg.pipeline
    combos = [Combination(p.baseline.method, a) for a in p.baselines]  # the strongest first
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


def scored_combinations(cfg: DictConfig) -> list[Combination]:
    """What score and report read: every combination of the pipeline, then one picked on the command line
    (``+aligner=sift_study``), which is scored too when it has a file."""
    return list(dict.fromkeys(all_combinations(cfg) + selected_combinations(cfg)))


def build_component(node: DictConfig):
    """``hydra.utils.instantiate`` of a component's ``impl``, every ``weights`` value in it a project path made
    absolute first (``resolve_path``: relative paths in the configuration are taken from the project root)."""

    def absolute(value, key=None):
        if isinstance(value, dict):
            return {k: absolute(v, k) for k, v in value.items()}
        if isinstance(value, list):
            return [absolute(v) for v in value]
        return str(resolve_path(value)) if key == "weights" and isinstance(value, str) else value

    return hydra.utils.instantiate(absolute(OmegaConf.to_container(node, resolve=True)), _convert_="all")


def uses_detections(aligner_cfg: DictConfig) -> bool:
    """The aligner class's own ``uses_detections`` attribute (no second copy of it in the config)."""
    return bool(get_class(aligner_cfg.impl._target_).uses_detections)


def component(cfg: DictConfig, group: str, name: str) -> DictConfig:
    """The composed config of one group option, taken from the command line if picked there."""
    picked = cfg.get(group)
    if picked is not None and picked.name == name:
        return picked
    return compose(config_name="config", overrides=task_overrides() + [f"+{group}={name}"])[group]


def task_overrides() -> list[str]:
    """The run's command-line overrides without its method/aligner picks and their settings (``aligner.impl.x=...``
    addresses the picked aligner only), so that the other components are composed with the rest."""
    if not HydraConfig.initialized():
        return []
    return [o for o in HydraConfig.get().overrides.task
            if o.lstrip("+~").split("=", 1)[0].split(".", 1)[0] not in SELECTION_GROUPS]


def selected_methods(cfg: DictConfig) -> list[str]:
    """The mask method picked with ``+method=...``, or every mask method of the pipeline."""
    return [cfg.method.name] if cfg.get("method") else list(cfg.pipeline.methods)


# What produced a result (report headers).

def params_hash(cfg: DictConfig) -> str:
    """``settings_hash`` of the composed, resolved configuration (minus Hydra's own settings)."""
    return settings_hash(OmegaConf.to_container(cfg, resolve=True))


def aligner_settings_hash(cfg: DictConfig, aligner: str) -> str:
    """``settings_hash`` of what builds ``aligner`` (its composed ``impl``, paths as configured): what its
    alignment CSVs record, and what score checks them against."""
    return settings_hash(OmegaConf.to_container(component(cfg, "aligner", aligner).impl, resolve=True))


def git_revision() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=PROJECT_ROOT, capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PROJECT_ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("+uncommitted" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
