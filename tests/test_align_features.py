"""One feature interface (issue 31): the landmark aligners that mask or steer local features take SIFT or a learned
backend as their ``fine`` aligner, picked in conf; over SIFT the generic masked aligner is the study's F."""

from __future__ import annotations

import numpy as np
import pytest
from confs import component, composed
from test_align_aligners import K, make_pair

from landmarks.align.features.aliked import AlikedBackend
from landmarks.align.features.xfeat import XFeatBackend
from landmarks.align.local_features import LocalFeatureAligner
from landmarks.align.masked_features import MaskedFeatureAligner
from landmarks.align.sift import SiftAligner
from stages.cli import build_component


def test_over_sift_the_masked_feature_aligner_is_the_studys_sift_masked():
    """Same keypoints, matches and votes: the study's F and MaskedFeatureAligner(fine=SIFT) agree exactly."""
    masked = MaskedFeatureAligner(fine=component("aligner", "sift"))
    study = component("aligner", "sift_masked")
    for k in (K, -K):
        for keep in (None, [0, 1], []):
            pair = make_pair(k, keep_query=keep)
            assert masked(*pair) == study(*pair), (k, keep)


@pytest.mark.parametrize("name", ["steered", "steered_xfeat", "masked_xfeat", "steered_aliked", "masked_aliked",
                                  "sift_masked"])
def test_the_backend_is_a_conf_choice(name, learned_weights):
    """Each composes with its backend from conf (SIFT, XFeat or ALIKED) and recovers the planted shift in both
    directions."""
    paths = [f"feature_weights.{key}={path}" for key, path in learned_weights.items()]
    node = composed(f"+aligner={name}", *paths).aligner
    aligner = build_component(node.impl)
    fine = getattr(aligner, "fine", aligner)
    expected = XFeatBackend if "xfeat" in name else AlikedBackend if "aliked" in name else None
    if expected is None:
        assert isinstance(fine, SiftAligner)
    else:
        assert isinstance(fine, LocalFeatureAligner) and isinstance(fine.backend, expected)
    for k in (K, -K):
        result = aligner(*make_pair(k))
        assert result.ok and abs(result.shift_px - k) <= 1.0, (name, k, result)


def test_the_masked_aligner_is_undecided_without_detections(xfeat_weights):
    aligner = build_component(composed("+aligner=masked_xfeat", f"feature_weights.xfeat={xfeat_weights}").aligner.impl)
    map_img, query_img, map_det, _ = make_pair(K, keep_query=[])
    assert not aligner(map_img, query_img, map_det, make_pair(K, keep_query=[])[3]).ok
    assert not aligner(map_img, query_img, None, None).ok
    assert np.isfinite(aligner(*make_pair(K)).shift_px)
