"""The cache's grain is the plug-in (issue 30): in a copy of the project, adding an aligner (its module and its conf
file with its role, then `python -m stages.params`) changes the dependencies of that aligner's new stages only, and
adding a mask method those of its own chain only. What changes is computed as DVC decides it: a stage re-runs when
it is new, when a dependency's content changed or when a tracked params.yaml value changed. The data dependencies (rectified images, detections) are the
same before and after, so only the code digests (the code stage's outputs) and params can differ."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import PROJECT_ROOT

COPIED = ("src", "stages", "conf", "dvc.yaml", "params.yaml", ".dvc/config")

ALIGNER = '''"""A planted aligner: the shift between the brightest columns."""

import numpy as np

from landmarks.align.base import Alignment


class BrightestColumnAligner:
    uses_detections = False

    def __init__(self, smooth_px: int):
        self.smooth_px = smooth_px

    def __call__(self, map_img, query_img, map_det=None, query_det=None):
        k = np.ones(self.smooth_px) / self.smooth_px
        col = lambda img: int(np.argmax(np.convolve(img.mean(axis=(0, 2)), k, mode="same")))  # noqa: E731
        return Alignment(float(col(query_img) - col(map_img)), 1, True)
'''

METHOD = '''"""A planted mask method: one brightest square per image."""

import numpy as np

from landmarks.masks.base import MaskJob, MaskResult


class BrightestSquareMasks:
    def __init__(self, side: int):
        self.side = side

    def plan(self, records):
        return [MaskJob((r.image_id,)) for r in records]

    def run(self, job, images, records):
        raise NotImplementedError  # never run here: only the dependencies are compared
'''


def _python(project: Path, *args: str) -> None:
    env = {**{k: v for k, v in os.environ.items() if k != "DVC_ROOT"},
           "PYTHONPATH": os.pathsep.join([str(project), str(project / "src")])}
    proc = subprocess.run([sys.executable, *args], cwd=project, capture_output=True, text=True, env=env, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]


def _content(path: Path) -> str:
    """sha256 of a file, or of a folder's files (their relative paths and bytes)."""
    h = hashlib.sha256()
    for f in sorted(p for p in ([path] if path.is_file() else path.rglob("*")) if p.is_file()):
        h.update(f.relative_to(path.parent).as_posix().encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def _state(project: Path) -> dict[str, tuple]:
    """Per DVC stage: the content of its code digests, its tracked params and its other dependencies that exist
    here (source folders, params.yaml; the data ones are absent in the copy, and the same before and after)."""
    from dvc.repo import Repo

    code = project / "results" / "code"
    with Repo(str(project), uninitialized=True) as repo:
        state = {}
        for stage in repo.index.stages:
            digests = tuple(sorted(
                (str(d.def_path), _content(Path(d.fs_path)))
                for d in stage.deps if Path(d.fs_path).is_relative_to(code)))
            params = tuple(sorted((str(p.def_path), repr(p.read_params())) for p in stage.params))
            source = tuple(sorted((str(d.def_path), _content(Path(d.fs_path))) for d in stage.deps
                                  if d not in stage.params and not Path(d.fs_path).is_relative_to(project / "results")))
            state[stage.name] = (digests, params, source)
        return state


@pytest.fixture
def project(tmp_path) -> Path:
    root = tmp_path / "project"
    for name in COPIED:
        src, dst = PROJECT_ROOT / name, root / name
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, dst)
    _python(root, "-m", "stages.code")
    return root


def _rerun(project: Path, before: dict) -> set[str]:
    _python(project, "-m", "stages.params")
    _python(project, "-m", "stages.code")
    after = _state(project)
    return {name for name, state in after.items() if before.get(name) != state}


def _stage_names(prefix: str, dataset: str, methods, aligners=None, seeds=(0,)) -> set[str]:
    if aligners is None:
        return {f"{prefix}@{dataset}-{m}-{s}" for m in methods for s in seeds}
    return {f"{prefix}@{dataset}-{m}-{a}-{s}" for m in methods for a in aligners for s in seeds}


@pytest.mark.slow
def test_a_new_aligner_changes_only_its_own_stages(project):
    import yaml

    before = _state(project)
    (project / "src" / "landmarks" / "align" / "brightest.py").write_text(ALIGNER)
    (project / "conf" / "aligner" / "brightest.yaml").write_text(
        "name: brightest\nrole: extra\nlabel: BC\nimpl:\n  _target_: landmarks.align.brightest.BrightestColumnAligner\n"
        "  smooth_px: 5\n")
    changed = _rerun(project, before)
    pipeline = yaml.safe_load((project / "params.yaml").read_text())["pipeline"]
    new = {name for name in changed if name not in before}
    assert new == _stage_names("align", "synthetic", pipeline["methods"], ["brightest"])
    # check_params and code read conf/ and the sources, plan_navigation every aligner's settings (a second's
    # work: navigate itself re-runs only if the plan's drives change); nothing else that existed before re-runs
    # for its own inputs (score, report and summary re-run once the new alignment files are there: they read
    # every combination).
    assert changed - new == {"check_params", "code", "plan_navigation"}, sorted(changed - new)


@pytest.mark.slow
def test_a_new_mask_method_changes_only_its_own_chain(project):
    import yaml

    before = _state(project)
    (project / "src" / "landmarks" / "masks" / "brightest.py").write_text(METHOD)
    (project / "conf" / "method" / "brightest.yaml").write_text(
        "name: brightest\nrole: study\nlabel: BS\nimpl:\n"
        "  _target_: landmarks.masks.brightest.BrightestSquareMasks\n  side: 8\n")
    changed = _rerun(project, before)
    pipeline = yaml.safe_load((project / "params.yaml").read_text())["pipeline"]
    new = {name for name in changed if name not in before}
    every = pipeline["aligners"] + pipeline["extra_aligners"]
    assert new == ({"generate_masks@synthetic-brightest"} | _stage_names("train", "synthetic", ["brightest"])
                   | _stage_names("infer", "synthetic", ["brightest"])
                   | _stage_names("align", "synthetic", ["brightest"], every))
    assert every == pipeline["method_aligners"]
    # pretrain, one stage for the whole sweep, writes the new method's start marker (a second's work; the other
    # methods' pooled folders keep their hashes, so their train stages stay cached); detector_digest (a second)
    # adds the new method's line, so the detector studies re-run with it
    assert changed - new == {"check_params", "code", "pretrain", "detector_digest@synthetic"}, sorted(changed - new)
