"""Stage-level values checked when the config is composed, and Ctrl-C (issue 33): one line naming the key, the
value and a good example, never a traceback; an interrupted stage says so in one line, exit code 130."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from conftest import PROJECT_ROOT
from tiny import last_line, stage_config

from stages.cli import StageError, check_config

BAD = [
    ("n_jobs=abc", "n_jobs='abc': must be a non-zero integer"),
    ("n_jobs=0", "n_jobs=0: must be a non-zero integer"),
    ("seed=-1", "seed=-1: must be an integer >= 0, e.g. seed=1"),
    ("seed=1.5", "seed=1.5: must be an integer"),
    ("pipeline.seeds=[0,0]", "pipeline.seeds=[0, 0]: must be a non-empty list of distinct integers"),
    ("pipeline.seeds=[]", "pipeline.seeds=[]: must be a non-empty list"),
    ("pipeline.seeds=[0,-2]", "pipeline.seeds=[0, -2]: must be"),
    ("train.threads=0", "train.threads=0: must be an integer >= 1"),
    ("infer.threads=two", "infer.threads='two': must be an integer >= 1"),
    ("train.lr=-0.1", "train.lr=-0.1: must be a number > 0"),
    ("train.lr=nan", "train.lr=nan: must be a number > 0"),
    ("train.epochs=0", "train.epochs=0: must be an integer >= 1"),
    ("train.val_fraction=1.0", "train.val_fraction=1.0: must be a number in [0, 1)"),
    ("train.spike_factor=0.5", "train.spike_factor=0.5: must be 0 (off) or a number > 1"),
    ("dataset=folders", "dataset.loader.root is not set: give it on the command line, e.g. dataset.loader.root="),
    ("dataset=rosbag", "dataset.loader.root is not set"),
]


@pytest.mark.parametrize("override, line", BAD, ids=[b[0] for b in BAD])
def test_a_bad_stage_level_value_is_one_line_naming_key_value_and_example(override, line):
    with stage_config([override]) as cfg, pytest.raises(StageError) as caught:
        check_config(cfg)
    assert line in str(caught.value) and "\n" not in str(caught.value)


def test_the_training_settings_have_one_rule_each_for_the_stage_check_and_fit():
    """A training range is written once (landmarks.detect.settings): each rule's example passes the stage check, and
    a value it refuses gives the stage's line and fit's ValueError the same words."""
    from landmarks.detect.settings import TRAINING_RULES, check_training_settings

    bad = {"lr_schedule": "linear", "early_stop_metric": "loss", "spike_factor": 1, "val_fraction": 1}
    for name, rule in TRAINING_RULES.items():
        with stage_config([f"train.{name}={rule.example}"]) as cfg:
            check_config(cfg)
        value = bad.get(name, -1)
        with stage_config([f"train.{name}={value}"]) as cfg, pytest.raises(StageError) as stage:
            check_config(cfg)
        with pytest.raises(ValueError) as library:
            check_training_settings(**{name: value})
        assert f"must be {rule.what}" in str(stage.value) and f"must be {rule.what}" in str(library.value)


def test_the_default_and_the_tiny_world_pass_the_checks():
    from tiny import TINY

    for overrides in ([], TINY, ["dataset=folders", "dataset.loader.root=/data/run"]):
        with stage_config(overrides) as cfg:
            check_config(cfg)


def test_the_command_line_prints_the_line_and_leaves_no_lock(tmp_path):
    results = tmp_path / "results"
    for override in ("dataset=folders", "seed=-1"):
        proc = subprocess.run([sys.executable, "-m", "stages.rectify", override, f"pipeline.results={results}"],
                              cwd=PROJECT_ROOT, capture_output=True, text=True)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
        assert last_line(proc.stderr).startswith("error: ") and ("dataset.loader.root" in proc.stderr
                                                                or "seed=-1" in proc.stderr)
    assert not results.exists()  # refused before anything is written, locks included


@pytest.mark.slow  # a stage's start and a few seconds of its work: CI, not the fast lane
def test_ctrl_c_is_one_line_and_exit_code_130(tmp_path):
    cmd = [sys.executable, "-m", "stages.rectify", f"pipeline.results={tmp_path / 'results'}", "n_jobs=1"]
    # A child inherits an ignored SIGINT, and Python then leaves it ignored: a library an earlier test ran in this
    # worker may have left SIGINT so (DVC's stage runner does when the handler before it was SIG_DFL). Ctrl-C in a
    # terminal reaches a stage with the default handler, so that is what the stage starts with here.
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen(cmd, cwd=PROJECT_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})
    finally:
        signal.signal(signal.SIGINT, before)
    started = time.monotonic()
    seen = ""
    while "rectify synthetic" not in seen and time.monotonic() - started < 120:  # the images are being written
        seen += proc.stderr.read(1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err[-2000:]
    assert last_line(err).startswith("interrupted: nothing half-written is left")
    assert not (tmp_path / "results" / "synthetic" / "rectified").exists()  # the unfinished output is not published


NAMES = [
    ("dataset.name=../x", "dataset.name='../x': must be a plain folder name"),
    ("dataset.name=a/b", "dataset.name='a/b'"),
    ("dataset.name=..", "dataset.name='..'"),
    ("dataset.name=.hidden", "dataset.name='.hidden'"),
    ("pipeline.datasets=[synthetic,../up]", "pipeline.datasets[1]='../up'"),
    ("pipeline.methods=[optflow,my-method]", "pipeline.methods[1]='my-method': must be a plain name without '-'"),
    ("pipeline.baseline.aligner=a/b", "pipeline.baseline.aligner='a/b'"),
]


@pytest.mark.parametrize("override, line", NAMES, ids=[n[0] for n in NAMES])
def test_a_name_that_would_leave_the_results_folder_is_refused(override, line):
    with stage_config([override]) as cfg, pytest.raises(StageError) as caught:
        check_config(cfg)
    assert line in str(caught.value) and "stay inside pipeline.results" in str(caught.value)


def test_every_layout_entry_is_checked():
    """Every name pipeline.layout joins into a path, enumerated from the composed config: none may climb out."""
    with stage_config([]) as cfg:
        keys = list(cfg.pipeline.layout)
    assert {"rectified", "seeds", "alignment", "report", "navigation", "pooled"} <= set(keys)
    for key in keys:
        for bad in ("../escape", "/abs"):
            with stage_config([f"pipeline.layout.{key}={bad}"]) as cfg, pytest.raises(StageError, match=key):
                check_config(cfg)


# Where a composed config may make the project write: the results root and the listed working folders (README).
WRITABLE = ("results", "weights", ".checkpoints", "multirun")
# Keys that name what a run reads, never writes (a user's recording).
INPUTS = ("dataset.loader.root",)
PATH_KEY = re.compile(r"(^|\.)(\w*dir|\w*root|results|checkpoints|\w*weights\w*|\w*file|\w*path)$")


def path_leaves(node, prefix: str = ""):
    """(dotted key, value) of every string leaf whose key names a path, or that sits in feature_weights."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        dotted = f"{prefix}{key}"
        if isinstance(value, (dict, list)):
            yield from path_leaves(value, dotted + ".")
        elif isinstance(value, str) and (PATH_KEY.search(dotted) or dotted.startswith("feature_weights.")):
            yield dotted, value


@pytest.mark.parametrize("group", ["method", "aligner"])
def test_every_path_of_every_composition_stays_in_the_results_or_a_working_folder(group):
    """Every path key of the config composed with each method or aligner (hydra's own included) is inside
    pipeline.results or weights/, .checkpoints/, multirun/ (or is the project root Hydra runs in, writing nothing:
    no output subdir), so no stage writes elsewhere; the recording's root is read only."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    names = sorted(p.stem for p in (PROJECT_ROOT / "conf" / group).glob("*.yaml"))
    seen = set()
    for name in names:
        with stage_config([f"+{group}={name}"]) as cfg:
            hydra = HydraConfig.get()
            assert hydra.output_subdir is None and hydra.job.chdir is False
            plain = {**OmegaConf.to_container(cfg, resolve=True),
                     "hydra": {"run": {"dir": hydra.run.dir}, "sweep": {"dir": hydra.sweep.dir}}}
        for key, value in path_leaves(plain):
            if key in INPUTS:
                continue
            seen.add(key)
            where = (PROJECT_ROOT / value).resolve()
            inside = where == PROJECT_ROOT and key == "hydra.run.dir" or any(
                where.is_relative_to(PROJECT_ROOT / w) for w in WRITABLE)
            assert inside, f"+{group}={name}: {key}={value!r} lies outside the results and the working folders"
    assert {"pipeline.results", "train.checkpoints", "weights_file", "hydra.sweep.dir"} <= seen
