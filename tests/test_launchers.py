"""Scaling out: the SLURM (submitit) launcher config composes, and a local multi-worker sweep gives the same
results as a serial one (issue 8)."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from tiny import run_stage

from stages.cli import CONFIG_DIR

ALIGNERS = ["template", "conv", "position", "sift_masked"]


def test_slurm_launcher_composes():
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["hydra/launcher=slurm", "+aligner=template"],
                      return_hydra_config=True)
        local = compose(config_name="config", return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith("submitit_launcher.SlurmLauncher")
    assert cfg.hydra.launcher.cpus_per_task == 2 and cfg.hydra.launcher.partition is None
    assert local.hydra.launcher._target_.endswith("joblib_launcher.JoblibLauncher") and local.hydra.launcher.n_jobs == 2


@pytest.mark.slow
def test_parallel_sweep_equals_serial_sweep(tiny, tmp_path):
    outputs = {}
    for launcher, extra in (("serial", ["hydra/launcher=basic"]), ("parallel", ["hydra.launcher.n_jobs=2"])):
        results = tmp_path / launcher
        shutil.copytree(tiny, results)
        run_stage("align", results, "+method=optflow", f"+aligner={','.join(ALIGNERS)}", *extra,
                  f"hydra.sweep.dir={tmp_path / launcher / 'multirun'}", flags=("-m",))
        outputs[launcher] = {a: pd.read_csv(results / "synthetic" / "seeds" / "0" / "alignment" / f"optflow-{a}.csv")
                             for a in ALIGNERS}
    for aligner in ALIGNERS:
        pd.testing.assert_frame_equal(outputs["parallel"][aligner], outputs["serial"][aligner])
