"""The artifact readers' one-line errors name the file and a command that rebuilds it with the run's own dataset
arguments (a recording's results folder is no conf/dataset option), its method and its seed."""

from __future__ import annotations

import json
import math
import re
import shlex

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import PROJECT_ROOT

from landmarks.artifacts.alignments import check_provenance, load_alignments, load_runs, write_alignment
from landmarks.artifacts.commands import dataset_args, no_detector_line, with_dataset
from landmarks.artifacts.detections import load_detections
from landmarks.artifacts.errors import ArtifactError
from landmarks.artifacts.layout import Combination, Layout
from landmarks.artifacts.rectified import Rectified
from landmarks.artifacts.timings import read_timing
from landmarks.data.records import DataError, Dataset, Pair

RECORDING = "dataset=folders 'dataset.loader.root=/data/my run'"  # what the stages pass for a folders recording


def layout_at(root, seed=0) -> Layout:
    names = yaml.safe_load((PROJECT_ROOT / "conf" / "pipeline.yaml").read_text())["layout"]
    return Layout(root, names, seed, "none")


def words(line: str) -> list[str]:
    """The arguments of the first `python -m stages.x ...` command quoted in ``line``."""
    return shlex.split(line.split("`")[1])


def rectified(tmp_path, n_pairs=3, dataset_args_=RECORDING) -> tuple[Layout, Rectified]:
    """A minimal rectified artifact of the recording "my_run": n_pairs pairs in one fold."""
    layout = layout_at(tmp_path / "my_run")
    root = layout.rectified
    root.mkdir(parents=True)
    ids = [f"p{p}_t{t}" for p in range(n_pairs) for t in (0, 1)]
    pd.DataFrame({"image_id": ids, "place": [int(i[1]) for i in ids], "traversal": [int(i[-1]) for i in ids],
                  "time": 0.0}).to_csv(root / "records.csv", index=False)
    pd.DataFrame({"pair_id": range(n_pairs), "map_id": [f"p{p}_t0" for p in range(n_pairs)],
                  "query_id": [f"p{p}_t1" for p in range(n_pairs)], "gt_px": 1.0}).to_csv(root / "pairs.csv", index=False)
    (root / "folds.json").write_text(json.dumps([{"index": 0, "train_ids": ids, "eval_pair_ids": list(range(n_pairs))}]))
    (root / "meta.json").write_text(json.dumps({"dataset": "my_run", "identity": "aaaa", "eval_width": 32,
                                                "working_size": [64, 32], "pyramid_levels": 1}))
    return layout, Rectified.open(root, dataset_args_)


def test_dataset_args_are_the_runs_dataset_selection():
    overrides = ["dataset=folders", "dataset.loader.root=/data/my run", "train.epochs=3", "pipeline.results=/r",
                 "seed=1", "rectify.width=64"]
    assert dataset_args(overrides, "my_run") == "dataset=folders 'dataset.loader.root=/data/my run' rectify.width=64 " \
                                                "pipeline.results=/r"
    assert dataset_args(["train.epochs=3"], "synthetic") == "dataset=synthetic"  # the default group, named
    assert dataset_args(overrides, "planetarium", own=False) == "dataset=planetarium pipeline.results=/r"
    assert with_dataset("python -m stages.score", RECORDING) == f"python -m stages.score {RECORDING}"
    assert with_dataset("python -m stages.score dataset=x", RECORDING) == "python -m stages.score dataset=x"
    assert no_detector_line("none", ["optflow", "temporal"]) == (
        "method 'none' is the baseline (no masks, no detector): pick one of pipeline.methods (optflow, temporal), "
        "e.g. +method=optflow")


def test_a_missing_rectified_artifact_names_the_runs_dataset(tmp_path):
    root = tmp_path / "my_run" / "rectified"
    with pytest.raises(ArtifactError) as exc:
        Rectified.open(root, RECORDING)
    line = str(exc.value)
    assert line.startswith(f"{root / 'meta.json'}: missing; run `python -m stages.rectify {RECORDING}` first")
    assert "dvc repro" not in line  # dvc repro rebuilds pipeline.datasets only
    with pytest.raises(ArtifactError, match=r"run `python -m stages.rectify dataset=planetarium` first"):
        Rectified.open(tmp_path / "planetarium" / "rectified")  # no arguments given: the results folder's name


def test_rectified_rebuild_commands_carry_the_recordings_arguments(tmp_path):
    _, rect = rectified(tmp_path)
    (rect.root / "pairs.csv").write_text("pair_id,map_id,query_id,gt_px\n")
    (rect.root / "meta.json").write_text(json.dumps({**rect.meta, "tables_digest": "0" * 64}))
    with pytest.raises(ArtifactError) as exc:
        Rectified.open(rect.root, RECORDING)
    assert words(str(exc.value)) == ["python", "-m", "stages.rectify", "dataset=folders",
                                     "dataset.loader.root=/data/my run"]
    (rect.root / "meta.json").write_text("{half")
    with pytest.raises(ArtifactError, match=r"corrupt rectified metadata .*re-run `python -m stages.rectify "
                                            r"dataset=folders 'dataset.loader.root=/data/my run'`"):
        Rectified.open(rect.root, RECORDING)


def _frame(pair_ids, rectified_id="aaaa"):
    return pd.DataFrame({"pair_id": list(pair_ids), "estimate_px": 1.0, "ok": True, "rectified": rectified_id,
                         "detect_s": 0.1, "match_s": 0.1, "seconds": 0.2, "map_s": 0.1})


def test_a_stale_alignment_of_seed_1_is_rebuilt_for_seed_1(tmp_path):
    layout, rect = rectified(tmp_path)
    combos = [Combination("optflow", "template")]
    write_alignment(layout.for_seed(1), combos[0], _frame(range(3), rectified_id="bbbb"))
    with pytest.raises(ArtifactError) as exc:
        load_runs(layout, rect, combos, [1])
    line = str(exc.value)
    assert str(layout.for_seed(1).alignment_csv("optflow", "template")) in line and "bbbb" in line
    assert words(line) == ["python", "-m", "stages.align", "dataset=folders", "dataset.loader.root=/data/my run",
                           "+method=optflow", "+aligner=template", "seed=1"]
    # the library default, without a command: the align stage with the dataset's arguments
    frames = load_alignments(layout.for_seed(1), combos)
    with pytest.raises(ArtifactError, match=rf"re-run `python -m stages.align {RECORDING}`"):
        check_provenance(frames, rect)


def test_an_alignment_of_other_pairs_names_its_csv_and_command(tmp_path):
    layout, rect = rectified(tmp_path)
    combo = Combination("optflow", "template")
    write_alignment(layout, combo, _frame(range(2)))
    with pytest.raises(ArtifactError) as exc:
        load_runs(layout, rect, [combo], [0])
    line = str(exc.value)
    assert line.startswith(f"{layout.alignment_csv('optflow', 'template')}: 2 rows for the 3 evaluation pairs; re-run")
    assert words(line)[2:] == ["stages.align", "dataset=folders", "dataset.loader.root=/data/my run",
                               "+method=optflow", "+aligner=template", "seed=0"]


def test_timings_of_other_pairs_name_the_align_command(tmp_path):
    layout, rect = rectified(tmp_path)
    combo = Combination("none", "sift")
    write_alignment(layout, combo, _frame(range(3)))
    timing = layout.alignment_timing_csv("none", "sift")
    pd.read_csv(timing).iloc[:2].to_csv(timing, index=False)
    with pytest.raises(ArtifactError) as exc:
        load_alignments(layout, [combo], rect)
    assert "timings of other pairs than" in str(exc.value)
    assert words(str(exc.value))[2:] == ["stages.align", "dataset=folders", "dataset.loader.root=/data/my run",
                                         "+method=none", "+aligner=sift"]  # the baseline's: no seed


@pytest.mark.parametrize("seeds, command", [([0], "seed=0"), ([0, 2], "-m seed=0,2")])
def test_no_alignment_at_all_names_the_align_command(tmp_path, seeds, command):
    layout, rect = rectified(tmp_path)
    with pytest.raises(ArtifactError, match=rf"no alignment results for seeds .*; run `python -m stages.align "
                                            rf"{RECORDING} {command}` first"):
        load_runs(layout, rect, [Combination("none", "sift")], seeds)


def test_detections_name_the_infer_command_of_their_method_and_seed(tmp_path):
    layout, rect = rectified(tmp_path)
    folder = layout.for_seed(2).detections_of("optflow")
    with pytest.raises(ArtifactError) as exc:
        load_detections(folder, rect, layout.for_seed(2).detections_timing("optflow"))
    line = str(exc.value)
    assert line.startswith(str(layout.for_seed(2).detections_timing("optflow")))
    assert words(line)[2:] == ["stages.infer", "dataset=folders", "dataset.loader.root=/data/my run",
                               "+method=optflow", "seed=2"]
    folder.mkdir(parents=True)
    (folder / "provenance.json").write_text(json.dumps({"rectified": rect.identity}))
    (folder / "fold0.json").write_text("{half")
    with pytest.raises(DataError, match=r"fold0.json: unreadable detections .*re-run `python -m stages.infer "
                                        rf"{RECORDING} \+method=optflow seed=2`"):
        load_detections(folder, rect)


def test_an_unreadable_timing_file_names_the_stage_that_writes_it(tmp_path):
    layout = layout_at(tmp_path / "d", seed=3)
    for path, command in [(layout.training_timing("optflow"), "python -m stages.train +method=optflow seed=3"),
                          (layout.detections_timing("temporal"), "python -m stages.infer +method=temporal seed=3"),
                          (layout.masks_timing("optflow"), "python -m stages.generate_masks +method=optflow"),
                          (layout.timings, "python -m stages.score")]:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("{half")
        with pytest.raises(ArtifactError, match=rf"unreadable timings .*; re-run `{re.escape(command)}`$"):
            read_timing(path)
    with pytest.raises(ArtifactError, match=rf"re-run `python -m stages.score {re.escape(RECORDING)}`$"):
        read_timing(layout.timings, f"python -m stages.score {RECORDING}")


def test_a_dataset_without_pairs_has_no_ground_truth():
    from landmarks.data.records import ImageRecord

    records = (ImageRecord("a", 0, 0, 0.0), ImageRecord("b", 0, 1, 1.0))

    def ds(gts):
        return Dataset("d", records, tuple(Pair(i, "a", "b", g) for i, g in enumerate(gts)), 1, 1, lambda i: None)

    assert ds([1.0]).has_ground_truth and not ds([math.nan]).has_ground_truth
    assert not ds([]).has_ground_truth  # a recording without ground_truth.csv: nothing to score


def test_align_line_without_ground_truth_has_no_mean_error():
    from landmarks.align.pairs import COLUMNS, alignment_line

    empty = pd.DataFrame(columns=COLUMNS)
    assert alignment_line("none-sift", empty, "out.csv") == "none-sift: aligned 0 pairs; no ground truth to score -> out.csv"
    frame = pd.DataFrame({"pair_id": [0, 1], "gt_px": np.nan, "estimate_px": 1.0, "error_px": np.nan, "ok": True,
                          "seconds": 0.01})
    line = alignment_line("none-sift", frame, "out.csv")
    assert line.startswith("none-sift: aligned 2 pairs (0 undecided); no ground truth to score") and "nan" not in line
