"""Every config composes, every component instantiates, and dvc.yaml's outputs are the stages' own paths."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import get_class, get_method

from stages.cli import CONFIG_DIR, PROJECT_ROOT, all_combinations, layout_of

GROUPS = {g: sorted(p.stem for p in (Path(CONFIG_DIR) / g).glob("*.yaml")) for g in ("dataset", "method", "aligner", "model")}


@pytest.fixture(scope="module")
def hydra_ctx():
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        yield


def test_default_config_composes(hydra_ctx):
    cfg = compose(config_name="config")
    assert cfg.dataset.name == "synthetic" and "method" not in cfg and "aligner" not in cfg
    assert len([c for c in all_combinations(cfg, extras=False)]) == 29


@pytest.mark.parametrize("dataset", GROUPS["dataset"])
def test_every_dataset_composes(hydra_ctx, dataset):
    # A user's recordings (folders, rosbag) are named after their root folder, so two never share results.
    recording = dataset in ("folders", "rosbag")
    root = ["dataset.loader.root=/data/parking lot 2"] if recording else []
    cfg = compose(config_name="config", overrides=[f"dataset={dataset}", *root])
    assert cfg.dataset.name == ("parking_lot_2" if recording else dataset)
    assert cfg.dataset.loader.name == cfg.dataset.name
    get_method(cfg.dataset.loader._target_)
    get_class(cfg.dataset.split._target_)


@pytest.mark.parametrize("group", ["method", "aligner"])
def test_every_method_and_aligner_composes_and_names_itself(hydra_ctx, group):
    for name in GROUPS[group]:
        cfg = compose(config_name="config", overrides=[f"+{group}={name}"])
        node = cfg[group]
        assert node.name == name, f"conf/{group}/{name}.yaml must say name: {name}"
        if node.impl is not None:
            get_class(node.impl._target_)


def test_pipeline_lists_only_existing_components(hydra_ctx):
    cfg = compose(config_name="config")
    for combo in all_combinations(cfg):
        assert combo.method in GROUPS["method"] and combo.aligner in GROUPS["aligner"]
    for d in cfg.pipeline.datasets:
        assert d in GROUPS["dataset"]


def test_dvc_outputs_are_the_layouts_paths(hydra_ctx):
    from dvc.repo import Repo

    cfg = compose(config_name="config")
    outs = {}
    with Repo(str(PROJECT_ROOT)) as repo:
        for stage in repo.index.stages:
            outs[stage.addressing] = {str(Path(o.fs_path).relative_to(PROJECT_ROOT)) for o in stage.outs}
    for dataset in cfg.pipeline.datasets:
        layout = layout_of(cfg, dataset)
        rel = lambda p: str(p.relative_to(PROJECT_ROOT))  # noqa: E731
        assert rel(layout.rectified) in outs[f"rectify@{dataset}"]
        baseline = cfg.pipeline.baseline
        produced = set().union(*outs.values())
        for combo in all_combinations(cfg):
            assert rel(layout.alignment_csv(combo.method, combo.aligner)) in produced or combo.method != baseline.method
        assert rel(layout.alignment_csv(baseline.method, baseline.aligner)) in produced
        assert rel(layout.scores) in produced and rel(layout.report) in produced


def _imported_files(module: str) -> set[Path]:
    """Project source files that ``module`` runs when imported, transitively: every ``landmarks``/``stages`` module
    it imports (``from a.b import c`` counts ``a/b/c.py`` when it is a module, else ``a/b``), with the ``__init__``
    of every package on the way (importing ``a.b.c`` runs ``a/__init__.py`` and ``a/b/__init__.py``)."""
    import ast

    def file_of(name: str) -> Path | None:
        base = PROJECT_ROOT / ("src" if name.startswith("landmarks") else "") / Path(*name.split("."))
        for path in (base.with_suffix(".py"), base / "__init__.py"):
            if path.is_file():
                return path
        return None

    def project(name: str) -> bool:
        return name.split(".")[0] in ("landmarks", "stages")

    seen, todo, files = set(), [module], set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]
        path = file_of(name)
        if path is None:
            continue
        files.add(path)
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and project(node.module):
                todo.append(node.module)
                todo += [f"{node.module}.{a.name}" for a in node.names if file_of(f"{node.module}.{a.name}")]
            elif isinstance(node, ast.Import):
                todo += [a.name for a in node.names if project(a.name)]
    return files


def test_every_stage_depends_on_the_code_it_imports():
    """A stage's output is a function of its code: each project file a stage imports must be one of its dvc.yaml
    deps (a file, or a folder holding it), or changing that file would not re-run the stage."""
    import re

    import yaml

    stages = yaml.safe_load((PROJECT_ROOT / "dvc.yaml").read_text())["stages"]
    for name, spec in stages.items():
        body = spec.get("do", spec)
        module = re.search(r"python -m (stages\.\w+)", body["cmd"]).group(1)
        deps = [PROJECT_ROOT / d for d in body.get("deps", []) if "${" not in d]
        for path in _imported_files(module):
            covered = any(path == d or d in path.parents for d in deps)
            assert covered, f"dvc.yaml stage {name!r} imports {path.relative_to(PROJECT_ROOT)} but does not depend on it"


def test_command_line_normalisation():
    """`method=`/`aligner=` mean `+method=`/`+aligner=`, and -m may come anywhere (argparse wants it first)."""
    from stages.cli import _normalise_selection_overrides

    argv = ["dataset=stromovka", "-m", "method=optflow,temporal", "+aligner=conv", "rectify.width=320"]
    assert _normalise_selection_overrides(argv) == [
        "-m", "dataset=stromovka", "+method=optflow,temporal", "+aligner=conv", "rectify.width=320"]
    assert _normalise_selection_overrides(["+aligner=template", "-m"]) == ["-m", "+aligner=template"]
