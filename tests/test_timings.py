"""Seconds apart from results (issue 30): each stage's timing file, and the readers that put them back together."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import PROJECT_ROOT

from landmarks.artifacts.alignments import load_alignments, write_alignment
from landmarks.artifacts.errors import ArtifactError
from landmarks.artifacts.layout import Combination, Layout
from landmarks.artifacts.timings import merged, read_scores, read_timing, split, split_each


def layout_at(root, seed=0) -> Layout:
    names = yaml.safe_load((PROJECT_ROOT / "conf" / "pipeline.yaml").read_text())["layout"]
    return Layout(root, names, seed, "none")


def test_split_and_merged_are_inverse():
    doc = {"mean_error_px": 3.0, "total_s": 0.1, "fps": 10.0}
    kept, seconds = split(doc, ("total_s", "fps", "map_s"))
    assert kept == {"mean_error_px": 3.0} and seconds == {"total_s": 0.1, "fps": 10.0}
    docs = {"a": doc, "b": {"mean_error_px": 1.0}}
    kept, seconds = split_each(docs, ("total_s", "fps"))
    assert seconds == {"a": {"total_s": 0.1, "fps": 10.0}, "b": {}}
    assert merged(kept, seconds) == docs and merged(kept, None) == kept


def test_read_timing_absent_is_none_unreadable_is_one_line(tmp_path):
    assert read_timing(tmp_path / "none.json") is None
    bad = tmp_path / "bad.json"
    bad.write_text("{half")
    with pytest.raises(ArtifactError, match="bad.json: unreadable timings"):
        read_timing(bad)
    scores, timings = tmp_path / "scores.json", tmp_path / "timings.json"
    scores.write_text(json.dumps({"m-a": {"mean_error_px": 2.0}}))
    assert read_scores(scores, timings) == {"m-a": {"mean_error_px": 2.0}}  # no timings file: scores as they are
    timings.write_text(json.dumps({"m-a": {"total_s": 0.5}}))
    assert read_scores(scores, timings) == {"m-a": {"mean_error_px": 2.0, "total_s": 0.5}}


def _frame(n=4, seconds=0.1):
    return pd.DataFrame({"pair_id": np.arange(n), "estimate_px": np.arange(n, dtype=float), "ok": True,
                         "detect_s": seconds, "match_s": seconds, "seconds": 2 * seconds, "map_s": seconds})


@pytest.mark.parametrize("method", ["optflow", "none"])  # a seed's combination, and the seed-free baseline
def test_alignment_estimates_reproduce_byte_for_byte_and_the_seconds_come_back(tmp_path, method):
    layout, combo = layout_at(tmp_path / "synthetic"), Combination(method, "sift")
    out, timing_out = write_alignment(layout, combo, _frame(seconds=0.1))
    first = out.read_bytes()
    assert "seconds" not in pd.read_csv(out).columns and list(pd.read_csv(timing_out).columns) == [
        "pair_id", "detect_s", "match_s", "seconds", "map_s"]
    write_alignment(layout, combo, _frame(seconds=0.3))  # the same estimates, other seconds
    assert out.read_bytes() == first
    frame = load_alignments(layout, [combo])[combo.name]
    assert frame["seconds"].tolist() == [0.6] * 4 and frame["estimate_px"].tolist() == [0, 1, 2, 3]
    assert (timing_out.parent.parent.parent == layout.seed_root) == (method != "none")


def test_timings_of_other_pairs_are_refused_in_one_line(tmp_path):
    layout, combo = layout_at(tmp_path / "synthetic"), Combination("optflow", "sift")
    write_alignment(layout, combo, _frame())
    timing = layout.alignment_timing_csv("optflow", "sift")
    pd.read_csv(timing).iloc[:2].to_csv(timing, index=False)
    with pytest.raises(ArtifactError, match="timings of other pairs than"):
        load_alignments(layout, [combo])


def test_each_stage_has_its_own_timing_file(tmp_path):
    a0, a1 = layout_at(tmp_path / "d"), layout_at(tmp_path / "d", seed=1)
    assert a0.masks_timing("m") == a1.masks_timing("m")  # the masks have no training seed
    paths = [a0.masks_timing("m"), a0.training_timing("m"), a0.detections_timing("m"),
             a0.alignment_timing_csv("m", "sift"), a1.training_timing("m")]
    assert len(set(paths)) == len(paths)
    assert all("timing" in p.parts for p in paths)


def test_score_refuses_an_alignment_made_with_other_aligner_settings(tmp_path, capsys):
    """Issue 33: each alignment CSV records its aligner's settings hash; scoring it under other settings is one line
    naming the file, both hashes and the command that rebuilds it."""
    from landmarks.artifacts.alignments import check_settings
    from landmarks.artifacts.settings import settings_hash

    layout, combo = layout_at(tmp_path / "synthetic"), Combination("optflow", "template")
    made_with = settings_hash({"vertical_slack_px": 4})
    frame = _frame()
    frame["settings"] = made_with
    write_alignment(layout, combo, frame)
    frames = load_alignments(layout, [combo])
    check_settings(frames, {combo.name: made_with}, lambda name: "python -m stages.align ...")  # the same: fine
    now = settings_hash({"vertical_slack_px": 8})
    assert now != made_with and settings_hash({"vertical_slack_px": 4}) == made_with
    with pytest.raises(ArtifactError, match=rf"optflow-template.csv: aligned with other settings of its aligner "
                                            rf"\({made_with}\) than conf/ composes now \({now}\); re-run `python"):
        check_settings(frames, {combo.name: now}, lambda name: "python -m stages.align ...")
    del frames[combo.name]["settings"]
    check_settings(frames, {combo.name: now}, lambda name: "python -m stages.align ...")
    assert "records no aligner settings" in capsys.readouterr().out


@pytest.mark.slow
def test_score_checks_the_settings_align_was_run_with(tiny, tmp_path):
    """The align stage records its aligner's settings; score, with the same overrides, scores the alignment (the
    baseline's settings composed without them: they address the picked aligner only); without them it refuses in
    one line naming the command that rebuilds the file."""
    import shutil

    from tiny import run_stage_inprocess

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    narrow = ["+method=optflow", "+aligner=template", "aligner.impl.vertical_slack_px=2"]
    run_stage_inprocess("align", results, *narrow)
    run_stage_inprocess("align", results, "+method=none", "+aligner=sift")
    frame = pd.read_csv(results / "synthetic" / "seeds" / "0" / "alignment" / "optflow-template.csv")
    assert frame["settings"].nunique() == 1
    run_stage_inprocess("score", results, *narrow)
    refused = run_stage_inprocess("score", results, "+method=optflow", "+aligner=template", check=False)
    assert refused.returncode == 2 and "optflow-template.csv: aligned with other settings of its aligner" in \
        refused.error and "re-run `python -m stages.align dataset=synthetic " in refused.error and \
        "+method=optflow +aligner=template seed=0`" in refused.error
