"""The scripts in benchmarks/ load as the project runs them (``python -m benchmarks.<name>``): every one imports,
none edits ``sys.path``, and the one config loader they share (``stages.cli.compose_config``) composes the very
configuration a stage gets for the same overrides."""

from __future__ import annotations

import ast
import importlib
import os
from pathlib import Path

import pytest
from conftest import PROJECT_ROOT
from omegaconf import OmegaConf
from tiny import TINY, stage_config

BENCHMARKS = PROJECT_ROOT / "benchmarks"
SCRIPTS = sorted(p for p in BENCHMARKS.glob("*.py") if p.name != "__init__.py")


def _edits_sys_path(tree: ast.AST) -> list[int]:
    """Lines that touch ``sys.path`` (``sys.path.insert``, ``sys.path[:] = ...``, ``from sys import path``)."""
    lines = [node.lineno for node in ast.walk(tree)
             if isinstance(node, ast.Attribute) and node.attr == "path"
             and isinstance(node.value, ast.Name) and node.value.id == "sys"]
    lines += [node.lineno for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module == "sys"
              and any(a.name == "path" for a in node.names)]
    return lines


def test_there_are_scripts():
    assert len(SCRIPTS) > 10, SCRIPTS


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_a_script_imports_without_running(script: Path):
    environ = dict(os.environ)
    try:
        module = importlib.import_module(f"benchmarks.{script.stem}")
    finally:  # a script may set thread counts for its own run: none of it leaks into the tests
        os.environ.clear()
        os.environ.update(environ)
    assert callable(getattr(module, "main", None)), f"{script.name} has no main()"


@pytest.mark.parametrize("script", [*SCRIPTS, BENCHMARKS / "__init__.py"], ids=lambda p: p.stem)
def test_no_script_edits_sys_path(script: Path):
    lines = _edits_sys_path(ast.parse(script.read_text()))
    assert not lines, f"{script.relative_to(PROJECT_ROOT)}:{lines[0]} edits sys.path; run it as python -m benchmarks.x"


OVERRIDE_LISTS = [
    [],
    ["dataset=planetarium", "rectify.width=320"],
    ["dataset=stromovka", "method=temporal", "+aligner=sift", "aligner.impl.window_px=5.0"],
    [*TINY, "pipeline.methods=[optflow]", "aligner=fused"],
]


@pytest.mark.parametrize("overrides", OVERRIDE_LISTS, ids=lambda o: " ".join(o) or "defaults")
def test_compose_config_is_what_a_stage_gets(overrides):
    from hydra.core.hydra_config import HydraConfig

    from stages.cli import component, compose_config

    with stage_config(overrides) as cfg:
        want = OmegaConf.to_container(cfg, resolve=True)
        want_task = list(HydraConfig.get().overrides.task)
        want_other = OmegaConf.to_container(component(cfg, "aligner", "steered").impl, resolve=True)
    with compose_config(overrides) as cfg:
        assert OmegaConf.to_container(cfg, resolve=True) == want
        assert list(HydraConfig.get().overrides.task) == want_task
        # another aligner of the run is composed with the run's overrides, as under the command line
        assert OmegaConf.to_container(component(cfg, "aligner", "steered").impl, resolve=True) == want_other


def test_compose_config_restores_hydra_and_nests():
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig

    from stages.cli import compose_config

    with compose_config(["dataset=planetarium"]) as outer:
        with compose_config(["dataset=stromovka"]) as inner:
            assert inner.dataset.name == "stromovka"
            assert list(HydraConfig.get().overrides.task) == ["dataset=stromovka"]
        assert list(HydraConfig.get().overrides.task) == ["dataset=planetarium"]
        assert GlobalHydra.instance().is_initialized()
        assert outer.dataset.name == "planetarium"
    assert not HydraConfig.initialized()
    assert not GlobalHydra.instance().is_initialized()


def test_compose_config_checks_as_a_stage_does():
    from hydra.core.hydra_config import HydraConfig

    from stages.cli import StageError, compose_config

    with pytest.raises(StageError, match="dataset.loader.root is not set"), compose_config(["dataset=folders"]):
        pass
    with pytest.raises(ValueError, match="not Hydra's flags"), compose_config(["-m", "dataset=planetarium"]):
        pass
    with compose_config(["dataset=folders"], check=False) as cfg:
        assert OmegaConf.is_missing(cfg.dataset.loader, "root")
    assert not HydraConfig.initialized()


def test_overrides_go_anywhere_among_the_options():
    import argparse

    from benchmarks import add_overrides, parse_args

    parser = argparse.ArgumentParser()
    parser.add_argument("--pairs", type=int, default=20)
    parser.add_argument("--methods", nargs="+", default=["optflow"])
    parser.add_argument("--grid", action="append", default=[])
    add_overrides(parser)
    args = parse_args(parser, ["dataset=planetarium", "--pairs", "5", "+aligner=sift"])
    assert (args.pairs, args.overrides) == (5, ["dataset=planetarium", "+aligner=sift"])
    assert parse_args(parser, []).overrides == []
    # after a list option, and an option's own value that looks like one
    args = parse_args(parser, ["--methods", "a", "b", "seed=1", "--grid", "impl.x=1,2", "~key"])
    assert (args.methods, args.grid, args.overrides) == (["a", "b"], ["impl.x=1,2"], ["seed=1", "~key"])
    with pytest.raises(SystemExit):
        parse_args(parser, ["planetarium"])
