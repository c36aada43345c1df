"""XFeat as a local-feature baseline (issue 31): the real, verified weights of the pinned wheel; a planted shift
recovered in both directions, a blank image undecided, the same answer twice, and no socket opened."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from landmarks.detect import weights as W


def aligner(weights: str, **impl):
    from confs import composed

    from stages.cli import build_component

    overrides = [f"aligner.impl.{k}={v}" for k, v in impl.items()]
    return build_component(composed("+aligner=xfeat", f"feature_weights.xfeat={weights}", *overrides).aligner.impl)


def textured(seed: int, h: int = 120, w: int = 360) -> np.ndarray:
    """A scene of blurred blobs and edges at several scales (RGB uint8)."""
    rng = np.random.default_rng(seed)
    img = np.zeros((h, w), np.float32)
    for sigma in (1.0, 3.0, 8.0):
        img += cv2.GaussianBlur(rng.random((h, w), np.float32), (0, 0), sigma) * sigma
    img = cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    return np.repeat(img[:, :, None], 3, axis=2)


@pytest.mark.parametrize("shift", [-12, 9])
def test_recovers_a_planted_shift_in_both_directions(xfeat_weights, shift):
    """gt = x(query) - x(map): the query is the scene moved right by ``shift`` pixels (a 320-wide crop of both)."""
    scene = textured(0)
    margin = 20
    map_img = scene[:, margin:margin + 320]
    query_img = scene[:, margin - shift:margin - shift + 320]
    result = aligner(xfeat_weights)(map_img, query_img)
    assert result.ok and abs(result.shift_px - shift) <= 1.0, result


def test_a_blank_image_is_undecided(xfeat_weights):
    blank = np.full((120, 320, 3), 128, np.uint8)
    result = aligner(xfeat_weights)(textured(1)[:, :320], blank)
    assert not result.ok


def test_the_same_pair_gives_the_same_answer(xfeat_weights):
    scene = textured(2)
    a = aligner(xfeat_weights)
    first, second = a(scene[:, :320], scene[:, 7:327]), aligner(xfeat_weights)(scene[:, :320], scene[:, 7:327])
    assert first == second and a(scene[:, :320], scene[:, 7:327]) == first


def test_no_socket_is_opened(xfeat_weights, no_network):
    """The network is built from the local file: kornia's downloads (torch.hub, urllib) and any socket fail here."""
    scene = textured(3)
    assert aligner(xfeat_weights)(scene[:, :320], scene[:, 5:325]).ok


def test_a_wrong_file_is_one_line_naming_it(tmp_path):
    from landmarks.align.features.xfeat import XFeatBackend

    bad = tmp_path / W.XFEAT.filename
    bad.write_bytes(b"not the weights")
    backend = XFeatBackend(weights=str(bad), top_k=64, detection_threshold=0.05, threads=1)
    with pytest.raises(W.WeightsError) as caught:
        backend.features(textured(4))
    assert str(bad) in str(caught.value) and "\n" not in str(caught.value)


def test_the_stage_refuses_a_weights_path_of_another_name(tmp_path):
    from tiny import run_stage_inprocess

    run = run_stage_inprocess("fetch_weights", tmp_path, f"feature_weights.xfeat={tmp_path / 'xfeat.pt'}", check=False)
    assert run.returncode == 2 and run.error.startswith("error: feature_weights.xfeat must end in xfeat-0f5187fd.pt")
