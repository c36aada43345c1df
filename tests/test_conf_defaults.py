"""One source of truth: a code default never disagrees with conf/.

For every component file (conf/aligner/*.yaml, conf/method/*.yaml, conf/method/refine/*.yaml), composed as the
stages compose it (interpolations resolved), the class its ``_target_`` names has a default equal to conf's value
for every parameter conf sets (or no default: a required parameter), and the file instantiates. Nested
``_target_`` nodes (fused's coarse and fine, the methods' refine) are checked in their own files.

The library's settings dataclasses and functions that take conf's values without a ``_target_`` (score, report's
viewer, navigate, infer, train, the colour-histogram helpers) follow the same rule, from a table: conf node ->
the callables it feeds, with the renames where a parameter has another name.
"""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

import pytest
from confs import composed
from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, OmegaConf

from stages.cli import CONFIG_DIR

CONF = Path(CONFIG_DIR)
FILES = [(g, p.relative_to(CONF / g).with_suffix("").as_posix())
         for g in ("aligner", "method") for p in sorted((CONF / g).rglob("*.yaml"))]


def code_defaults(cls) -> dict:
    """Parameter name -> default of a class's constructor (dataclass fields or ``__init__``); required ones absent."""
    if dataclasses.is_dataclass(cls):
        out = {}
        for f in dataclasses.fields(cls):
            if f.init and f.default is not dataclasses.MISSING:
                out[f.name] = f.default
            elif f.init and f.default_factory is not dataclasses.MISSING:
                out[f.name] = f.default_factory()
        return out
    params = inspect.signature(cls.__init__).parameters
    return {n: p.default for n, p in params.items() if p.default is not inspect.Parameter.empty}


def target_node(group: str, name: str) -> DictConfig | None:
    node = composed(f"+{group}={name}")[group]
    return node.get("impl") if "impl" in node else node


def test_every_component_file_is_covered():
    names = {f"{g}/{n}" for g, n in FILES}
    assert {"aligner/sift", "aligner/sift_study", "method/temporal", "method/refine/default"} <= names


@pytest.mark.parametrize("group,name", FILES, ids=[f"{g}/{n}" for g, n in FILES])
def test_code_defaults_equal_conf(group, name):
    node = target_node(group, name)
    if node is None:  # conf/method/none.yaml: no mask method
        return
    cls = get_class(node._target_)
    defaults = code_defaults(cls)
    values = OmegaConf.to_container(node, resolve=True)
    disagree = {}
    for key, value in values.items():
        if key.startswith("_") or (isinstance(value, dict) and "_target_" in value):
            continue
        if key in defaults and defaults[key] != value:
            disagree[key] = (defaults[key], value)
    assert not disagree, f"{cls.__name__}: code default != conf/{group}/{name}.yaml (code, conf): {disagree}"


@pytest.mark.parametrize("group,name", FILES, ids=[f"{g}/{n}" for g, n in FILES])
def test_every_component_file_instantiates(group, name):
    node = target_node(group, name)
    if node is not None:
        assert isinstance(instantiate(node, _convert_="all"), get_class(node._target_))


def test_a_disagreeing_default_is_caught():
    @dataclasses.dataclass
    class Toy:
        radius: float = 6.4
        width: int = dataclasses.field(default_factory=lambda: 320)

    class Plain:
        def __init__(self, n: int, m: int = 500) -> None: ...

    assert code_defaults(Toy) == {"radius": 6.4, "width": 320}
    assert code_defaults(Plain) == {"m": 500}


# ----------------------------------------------------------------------------------------------------------------
# Settings and functions whose parameters conf/ sets (not through a _target_): the same rule, a default equals
# conf's value or there is none. Each row: the conf node (a dotted path in the composed config), the callables that
# take its values, and the renames (conf key -> parameter) where a parameter has another name.

def _settings_table():
    from landmarks.align.colour_hist import gray_histograms, histogram_distances
    from landmarks.detect.augment import PhotometricAugmentation
    from landmarks.detect.detector import live_detector
    from landmarks.detect.infer import detect, predict
    from landmarks.detect.infer_folds import InferenceSettings
    from landmarks.detect.train import fit
    from landmarks.detect.train_folds import TrainingSettings
    from landmarks.evaluate import errors, figures, stats
    from landmarks.evaluate.settings import ScoreSettings, ViewerSettings
    from landmarks.evaluate.viewer import pick_pairs
    from landmarks.navigation.experiment import NavigationSettings
    from landmarks.navigation.figures import plot_trajectories
    from landmarks.navigation.metrics import run_metrics
    from landmarks.navigation.odometry import OdometryError
    from landmarks.navigation.path import TaughtPath
    from landmarks.navigation.repeat import RepeatSettings
    from landmarks.navigation.teach import teach
    from landmarks.realtime.profile import FastDetector

    # reference_width=None goes with width=None: lengths taken unscaled (scale_px: both widths or neither)
    threshold = {"failure_px": "threshold_px", "reference_width": None}
    grid = {"cdf_max_px": "max_t_px", "cdf_step_px": "step_px", "reference_width": None}
    return [
        ("score", [ScoreSettings], {}),
        ("score", [errors.cdf_grid, errors.cdf_on_grid], grid),
        ("score", [errors.failure_rate, errors.clipped_mean_error, errors.area_under_cdf,
                   errors.mean_error_excluding_failures, errors.score, errors.unscored, errors.score_frame,
                   stats.meaningfulness_test, stats.meaningfulness_tests, stats.difference_test], threshold),
        ("score", [stats.rank_aligners, stats.select_representatives], {**threshold, "tie_tolerance": "tolerance"}),
        ("score", [figures.plot_cdf, figures.plot_cdf_grid], {**threshold, "cdf_max_px": "max_t_px"}),
        ("score", [figures.plot_error_distribution, figures.plot_error_by_hour], threshold),
        ("report.viewer", [ViewerSettings], {}),
        ("report.viewer", [pick_pairs], {"largest": "n_largest", "typical": "n_typical"}),
        ("navigate", [NavigationSettings, run_metrics, plot_trajectories], {}),
        ("navigate", [teach], {"render": None}),  # teach's render is the renderer, conf's the pyramid/direct mode
        ("navigate.path", [TaughtPath.from_route], {}),
        # conf's latency_s is a mode (fixed, measured, ...) the experiment turns into each run's number
        ("navigate.repeat", [RepeatSettings], {"latency_s": None}),
        ("navigate.odometry", [OdometryError], {}),
        ("infer", [InferenceSettings, detect, live_detector, FastDetector], {}),
        # predict's min_score=None is "unfiltered" (fit's validation scores every detection), not a filter value
        ("infer", [predict], {"min_score": None}),
        ("train", [TrainingSettings, fit], {}),
        ("train.augment", [PhotometricAugmentation], {"enabled": None}),  # enabled: None or an augmentation
        ("aligner.impl", [gray_histograms, histogram_distances], {}),
    ]


def callable_defaults(fn) -> dict:
    """:func:`code_defaults` for a class, a function's keyword defaults otherwise."""
    if inspect.isclass(fn):
        return code_defaults(fn)
    return {n: p.default for n, p in inspect.signature(fn).parameters.items()
            if p.default is not inspect.Parameter.empty}


def callable_parameters(fn) -> set[str]:
    if inspect.isclass(fn) and dataclasses.is_dataclass(fn):
        return {f.name for f in dataclasses.fields(fn)}
    return set(inspect.signature(fn.__init__ if inspect.isclass(fn) else fn).parameters)


def conf_node(path: str) -> dict:
    cfg = composed("+aligner=colour_hist") if path.startswith("aligner") else composed()
    node = OmegaConf.select(cfg, path)
    assert node is not None, f"no {path} in the composed config"
    return OmegaConf.to_container(node, resolve=True)


@pytest.mark.parametrize("row", range(len(_settings_table())), ids=lambda i: _settings_table()[i][0])
def test_settings_defaults_equal_conf(row):
    path, callables, renames = _settings_table()[row]
    values = {renames.get(k, k): v for k, v in conf_node(path).items()}
    values.pop(None, None)  # a rename to None: that parameter means something else (see the table)
    for fn in callables:
        name = getattr(fn, "__qualname__", str(fn))
        assert values.keys() & callable_parameters(fn), f"{name} takes nothing conf's {path} sets: a stale row"
        defaults = callable_defaults(fn)
        disagree = {k: (defaults[k], v) for k, v in values.items() if k in defaults and defaults[k] != v}
        assert not disagree, f"{name}: code default != conf's {path} (code, conf): {disagree}"


def test_a_disagreeing_function_default_is_caught():
    def toy(errors, *, threshold_px: float = 70.0, max_t_px: float) -> None: ...

    assert callable_defaults(toy) == {"threshold_px": 70.0}
    assert callable_parameters(toy) == {"errors", "threshold_px", "max_t_px"}
