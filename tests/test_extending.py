"""What README's "Extending" says, proved: a new aligner, mask method or dataset is a class and a conf file (whose
`role:` puts it in the sweep once `python -m stages.params` regenerates conf/roster.yaml) and runs through the stages.

Each test copies conf/ to a temporary folder, adds the new files there (the project's own conf/ stays as it is),
writes the new class to a module on sys.path, and runs the stages in-process on that configuration.
"""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import pandas as pd
import pytest
from conftest import PROJECT_ROOT
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import open_dict

from stages.cli import _normalise_selection_overrides, all_combinations
from stages.roster import generated_conf

SMALL = ["dataset.loader.n_places=4", "dataset.loader.n_traversals=4", "dataset.loader.width=320",
         "dataset.loader.height=160", "dataset.split.n_eval_traversals=1", "rectify.width=320", "n_jobs=1"]

PLUGIN = '''
import numpy as np
from landmarks.align.base import Alignment
from landmarks.masks.base import MaskJob, MaskResult


class BrightestColumn:
    """Shift = where the query's brightest column is, minus the map's."""
    uses_detections = False

    def __init__(self, smooth_px: int):
        self.smooth_px = smooth_px

    def __call__(self, map_img, query_img, map_det=None, query_det=None):
        k = np.ones(self.smooth_px) / self.smooth_px
        col = lambda img: int(np.argmax(np.convolve(img.mean(axis=(0, 2)), k, mode="same")))
        return Alignment(float(col(query_img) - col(map_img)), 1, True)


class BrightestSquare:
    """One mask per image: the brightest ``side`` x ``side`` square."""

    def __init__(self, side: int):
        self.side = side

    def plan(self, records):
        return [MaskJob((r.image_id,)) for r in records]

    def run(self, job, images, records):
        out = {}
        for image_id in job.targets:
            gray = images[image_id].mean(axis=2)
            s = self.side
            y, x = np.unravel_index(np.argmax(gray[: gray.shape[0] - s, : gray.shape[1] - s]), gray.shape)
            mask = np.zeros((1, *gray.shape), bool)
            mask[0, y:y + s, x:x + s] = True
            out[image_id] = mask
        return MaskResult(out)
'''


BRIGHTEST_COLUMN = """
    name: brightest_column
    role: extra
    label: BC
    impl:
      _target_: my_plugin.BrightestColumn
      smooth_px: 5
    """  # the new aligner's conf file


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A copy of conf/ to extend, and the plugin module importable."""
    conf = tmp_path / "conf"
    shutil.copytree(PROJECT_ROOT / "conf", conf)
    (tmp_path / "my_plugin.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def write(path: Path, text: str) -> None:
    path.write_text(textwrap.dedent(text).lstrip())


def run_stage(name: str, conf: Path, overrides: list[str]) -> None:
    import importlib

    saved = HydraConfig.instance().cfg
    try:
        with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
            cfg = compose("config", overrides=_normalise_selection_overrides(overrides), return_hydra_config=True)
            HydraConfig.instance().set_config(cfg)
            with open_dict(cfg):
                del cfg["hydra"]
            importlib.import_module(f"stages.{name}").run(cfg)
    finally:
        HydraConfig.instance().cfg = saved


def test_a_new_aligner_is_a_class_and_a_conf_file(project):
    conf, results = project / "conf", project / "results"
    write(conf / "aligner" / "brightest_column.yaml", BRIGHTEST_COLUMN)
    base = SMALL + [f"pipeline.results={results}"]
    run_stage("rectify", conf, base)
    run_stage("align", conf, base + ["+aligner=brightest_column"])
    frame = pd.read_csv(results / "synthetic" / "alignment" / "none-brightest_column.csv")
    assert len(frame) > 0 and frame["ok"].all() and frame["estimate_px"].notna().all()
    # Its role puts it in the sweep once the roster is regenerated (DVC's matrix and score/report read the same list).
    for path, text in generated_conf(conf).items():
        path.write_text(text)
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose("config")
    assert "optflow-brightest_column" in [c.name for c in all_combinations(cfg)]
    assert "brightest_column" in cfg.pipeline.extra_aligners


@pytest.mark.slow  # score and report on the tiny run: about half a minute
def test_a_new_aligner_runs_with_every_mask_method_and_enters_the_scores_and_the_report(project, tiny_run):
    """Its conf file's role (extra) and a regenerated roster put it in the sweep: the align stage runs it with each
    of the run's mask methods, and score and report, which read every combination, take it in."""
    import json

    from tiny import TINY_METHODS, TINY_RUN

    conf, results = project / "conf", project / "results"
    write(conf / "aligner" / "brightest_column.yaml", BRIGHTEST_COLUMN)
    for path, text in generated_conf(conf).items():
        path.write_text(text)
    shutil.copytree(tiny_run, results)
    world = [*TINY_RUN, f"pipeline.results={results}"]
    run_stage("align", conf, [*world, "+aligner=brightest_column"])
    for name in ("score", "report"):
        run_stage(name, conf, world)
    new = {f"{m}-brightest_column" for m in TINY_METHODS}
    assert new <= set(json.loads((results / "synthetic" / "scores.json").read_text()))
    report = (results / "synthetic" / "report.md").read_text()
    assert all(name in report for name in new)


def test_a_new_mask_method_is_a_class_and_a_conf_file(project):
    conf, results = project / "conf", project / "results"
    write(conf / "method" / "bright.yaml", """
        name: bright
        role: study
        label: BR
        impl:
          _target_: my_plugin.BrightestSquare
          side: 12
        """)
    base = SMALL + [f"pipeline.results={results}", "dataset.max_train_images=6"]
    run_stage("rectify", conf, base)
    run_stage("generate_masks", conf, base + ["+method=bright"])
    masks = results / "synthetic" / "masks" / "bright"
    assert (masks / "fold0.json").is_file() and (masks / "metrics.json").is_file()


def test_a_new_dataset_is_a_conf_file(project):
    conf, results = project / "conf", project / "results"
    root = project / "my_run"
    shutil.copytree(PROJECT_ROOT / "tests" / "corpus" / "base", root)
    text = (conf / "dataset" / "folders.yaml").read_text()
    text = text.replace("name: ${root_name:${dataset.loader.root}}", "name: my_run").replace("root: ???", f"root: {root}")
    (conf / "dataset" / "my_run.yaml").write_text(text)
    run_stage("rectify", conf, ["dataset=my_run", f"pipeline.results={results}", "n_jobs=1"])
    run_stage("align", conf, ["dataset=my_run", f"pipeline.results={results}", "+aligner=sift"])
    frame = pd.read_csv(results / "my_run" / "alignment" / "none-sift.csv")
    assert len(frame) > 0 and frame["gt_px"].notna().all()
