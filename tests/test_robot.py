"""teach, then a recorded repeat (issue 35): a bag whose odometry falls exactly on each place, replayed with
``landmarks-repeat``, gives the align stage's shifts on the same pairs; the correction bag reads back with one
message per aligned frame; a bad map file is one line."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pandas as pd
import pytest
from tiny import run_stage_inprocess

from landmarks.artifacts.rectified import Rectified
from landmarks.data.rosbag import write_bag
from landmarks.robot.cli import main as repeat_main


@pytest.fixture(scope="module")
def taught(tiny, tmp_path_factory):
    """The tiny world aligned and taught for the SIFT baseline and for optflow-steered (a landmark aligner with
    its detector), and its evaluated traversal recorded as a bag whose odometry is exactly on the places."""
    results = tmp_path_factory.mktemp("robot") / "results"
    shutil.copytree(tiny, results)
    maps = {}
    for method, aligner in (("none", "sift"), ("optflow", "steered")):
        run_stage_inprocess("align", results, f"+method={method}", f"+aligner={aligner}")
        maps[f"{method}-{aligner}"] = results / f"{method}-{aligner}.routemap"
        run_stage_inprocess("teach", results, f"+method={method}", f"+aligner={aligner}",
                            f"teach.out={maps[f'{method}-{aligner}']}")
    rect = Rectified.open(results / "synthetic" / "rectified")
    pairs = rect.eval_pairs
    query_trav = rect.record_by_id[pairs[0].query_id].traversal
    queries = sorted((r for r in rect.records if r.traversal == query_trav), key=lambda r: r.place)
    stamps = [int(1_700_000_000e9 + k * 1e9) for k in range(len(queries))]
    images = [(t, rect.image(r.image_id)) for t, r in zip(stamps, queries)]
    odometry = [(t, float(r.place), 0.0, 0.0) for t, r in zip(stamps, queries)]
    bag = write_bag(results / "repeat.bag", images, odometry)
    # ground truth in source (working) pixels, relative to the map: the evaluation width is half
    gt = {rect.record_by_id[p.query_id].place: p.gt_px * 2 for p in pairs}
    (results / "ground_truth.csv").write_text("traversal,place,shift_px\n" + "".join(
        f"repeat,{k},{s!r}\n" for k, s in sorted(gt.items())))
    return results, maps, bag, rect


@pytest.mark.slow  # the tiny world's alignment and teach for two combinations, and the repeats
@pytest.mark.parametrize("combination, workers", [("none-sift", 1), ("optflow-steered", 1), ("optflow-steered", 2)])
def test_repeat_on_a_recording_gives_the_align_stages_shifts(taught, tmp_path, combination, workers, capsys):
    """With two frames in flight (two copies of the map, its detector included), every frame the same."""
    results, maps, bag, rect = taught
    out = tmp_path / "out"
    repeat_main([str(maps[combination]), str(bag), "--out", str(out), "--ground-truth",
                 str(results / "ground_truth.csv"), "--workers", str(workers)])
    printed = capsys.readouterr().out
    assert "frames aligned (0 dropped)" in printed and "mean error" in printed
    frames = pd.read_csv(out / "frames.csv")
    csv = next((results / "synthetic").rglob(f"{combination}.csv"))
    aligned = pd.read_csv(csv)
    by_query = {rect.record_by_id[q].place: row for q, row in zip(aligned.query_image, aligned.itertuples())}
    assert len(frames) == len(by_query)
    for f in frames.itertuples():
        want = by_query[int(round(f.distance_m))]
        assert f.place == want.map_image and f.aligned
        assert f.shift_px == pytest.approx(want.estimate_px, abs=1e-6) and f.votes == want.votes
        assert f.error_px == pytest.approx(want.error_px, abs=1e-6)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["workers"] == workers and summary["frames_per_s"] > 0
    assert summary["mean_error_px"] == pytest.approx(aligned.error_px.mean(), abs=1e-6)
    from rosbags.highlevel import AnyReader

    with AnyReader([out / "correction.bag"]) as reader:
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    assert len(msgs) == summary["aligned"] == summary["correction_messages"]
    assert [round(m.vector.x, 6) for m in msgs] == [round(s if ok else 0.0, 6)
                                                    for s, ok in zip(frames.shift_px, frames.ok)]


@pytest.mark.slow
def test_a_bad_map_file_is_one_line_and_exit_2(taught, tmp_path, capsys):
    results, maps, bag, _ = taught
    broken = tmp_path / "broken.routemap"
    broken.write_bytes(maps["none-sift"].read_bytes()[:1000])
    with pytest.raises(SystemExit) as stop:
        repeat_main([str(broken), str(bag), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2 and len(err) == 1 and "not a route map file" in err[0] and str(broken) in err[0]
    assert not (tmp_path / "out").exists()


def test_a_frame_is_prepared_as_rectify_prepared_the_map():
    from landmarks.robot.recording import Preparation

    img = (np.random.default_rng(0).random((64, 128, 3)) * 255).astype(np.uint8)
    prepared = Preparation((64, 32), 1)(img)
    assert prepared.shape == (16, 32, 3)
    assert np.array_equal(prepared, cv2.pyrDown(cv2.resize(img, (64, 32), interpolation=cv2.INTER_AREA)))
