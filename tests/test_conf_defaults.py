"""One source of truth: a code default never disagrees with conf/.

For every component file (conf/aligner/*.yaml, conf/method/*.yaml, conf/method/refine/*.yaml), composed as the
stages compose it (interpolations resolved), the class its ``_target_`` names has a default equal to conf's value
for every parameter conf sets (or no default: a required parameter), and the file instantiates. Nested
``_target_`` nodes (fused's coarse and fine, the methods' refine) are checked in their own files.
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
