"""Learned local features (issue 31): ALIKED and DISK with SIFT's matching rules and with their LightGlue, XFeat
with LighterGlue, on the real, verified weights of the pinned wheels: a planted shift recovered in both directions, a
blank image undecided, the same answer twice, no socket opened, and a wrong or unknown file refused in one line."""

from __future__ import annotations

import numpy as np
import pytest
from test_align_xfeat import textured

from landmarks.align.features import pins
from landmarks.align.features.lightglue import LightGlueMatcher, renamed
from landmarks.detect import weights as W
from landmarks.detect.weights import WeightsError

GLUED = ["aliked_lightglue", "disk_lightglue", "xfeat_lighterglue"]
LEARNED = ["aliked", *GLUED]


def aligner(name: str, weights: dict[str, str]):
    from confs import composed

    from stages.cli import build_component

    paths = [f"feature_weights.{key}={path}" for key, path in weights.items()]
    return build_component(composed(f"+aligner={name}", *paths).aligner.impl)


@pytest.mark.parametrize("name", LEARNED)
@pytest.mark.parametrize("shift", [-12, 9])
def test_recovers_a_planted_shift_in_both_directions(learned_weights, name, shift):
    """gt = x(query) - x(map): the query is the scene moved right by ``shift`` pixels (a 320-wide crop of both)."""
    scene = textured(0)
    margin = 20
    result = aligner(name, learned_weights)(scene[:, margin:margin + 320], scene[:, margin - shift:margin - shift + 320])
    assert result.ok and abs(result.shift_px - shift) <= 1.0, (name, result)


@pytest.mark.parametrize("name", LEARNED)
def test_a_blank_image_is_undecided(learned_weights, name):
    blank = np.full((120, 320, 3), 128, np.uint8)
    assert not aligner(name, learned_weights)(textured(1)[:, :320], blank).ok


@pytest.mark.parametrize("name", LEARNED)
def test_the_same_pair_gives_the_same_answer_and_teach_repeat_is_a_call(learned_weights, name):
    scene = textured(2)
    a, b = aligner(name, learned_weights), aligner(name, learned_weights)
    first = a(scene[:, :320], scene[:, 7:327])
    assert first == b(scene[:, :320], scene[:, 7:327]) == a(scene[:, :320], scene[:, 7:327])
    assert a.repeat(a.teach(scene[:, :320]), scene[:, 7:327]) == first


def test_no_socket_is_opened(learned_weights, no_network):
    """Every network is built from the local files: kornia's downloads (torch.hub, urllib) and any socket fail."""
    scene = textured(3)
    for name in LEARNED:
        assert aligner(name, learned_weights)(scene[:, :320], scene[:, 5:325]).ok, name


def test_a_wrong_file_is_one_line_naming_it(tmp_path):
    from landmarks.align.features.aliked import AlikedBackend

    bad = tmp_path / pins.ALIKED_N16.filename
    bad.write_bytes(b"not the weights")
    backend = AlikedBackend(weights=str(bad), max_keypoints=64, detection_threshold=0.2, nms_radius=2, threads=1,
                            channels_last=False)
    with pytest.raises(WeightsError) as caught:
        backend.features(textured(4))
    assert str(bad) in str(caught.value) and "sha256 mismatch" in str(caught.value) and "\n" not in str(caught.value)


def test_another_features_matcher_is_refused_in_one_line(learned_weights):
    """DISK's LightGlue file given as ALIKED's: the checksum names the file before any weight is loaded."""
    matcher = LightGlueMatcher(weights=learned_weights["disk_lightglue"], features="aliked", filter_threshold=0.1,
                               depth_confidence=0.95, width_confidence=0.99, threads=1)
    with pytest.raises(WeightsError, match="sha256 mismatch") as caught:
        matcher.model()
    assert learned_weights["disk_lightglue"] in str(caught.value) and "\n" not in str(caught.value)
    with pytest.raises(ValueError, match="features must be one of"):
        LightGlueMatcher(weights="x", features="superpoint", filter_threshold=0.1, depth_confidence=0.95,
                         width_confidence=0.99, threads=1)


def test_older_layer_names_are_renamed_and_others_kept():
    state = {"self_attn.0.Wqkv.weight": 1, "cross_attn.8.ffn.0.bias": 2, "transformers.1.self_attn.out_proj.weight": 3,
             "log_assignment.0.final_proj.weight": 4}
    assert renamed(state, 9) == {"transformers.0.self_attn.Wqkv.weight": 1, "transformers.8.cross_attn.ffn.0.bias": 2,
                                 "transformers.1.self_attn.out_proj.weight": 3, "log_assignment.0.final_proj.weight": 4}


def test_fetch_downloads_each_wheel_once_and_refuses_a_wrong_sha256(tmp_path, monkeypatch):
    """Two files of one wheel: one pip download; a file whose bytes do not match its pin: one line naming it."""
    import zipfile
    from dataclasses import replace

    calls = []

    def fake_download(requirement, folder, pip):
        calls.append(requirement)
        wheel = tmp_path / "wheel" / "w-1-py3-none-any.whl"
        wheel.parent.mkdir(exist_ok=True)
        with zipfile.ZipFile(wheel, "w") as z:
            z.writestr("a.pth", b"alpha")
            z.writestr("b.pth", b"beta")
        return wheel

    monkeypatch.setattr(W, "download_wheel", fake_download)
    a = W.PinnedWeights("w==1", "a.pth", W.sha256_bytes(b"alpha"), "a.pth")
    b = W.PinnedWeights("w==1", "b.pth", W.sha256_bytes(b"beta"), "b.pth")
    out = W.fetch_all([(a, tmp_path / "out" / "a.pth"), (b, tmp_path / "out" / "b.pth")])
    assert calls == ["w==1"] and [p.read_bytes() for p in out] == [b"alpha", b"beta"]
    assert W.fetch_all([(a, out[0])]) == [out[0]] and calls == ["w==1"]  # verified files are kept
    with pytest.raises(WeightsError, match=r"w-1-py3-none-any.whl:b.pth: sha256 mismatch") as caught:
        W.fetch_all([(replace(b, sha256="0" * 64), tmp_path / "other" / "b.pth")])
    assert "\n" not in str(caught.value) and not (tmp_path / "other" / "b.pth").exists()
