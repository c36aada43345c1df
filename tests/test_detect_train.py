"""fit: a tiny from-scratch detector learns a planted rectangle; a resumed run equals an uninterrupted one."""

import io

import numpy as np
import pytest
import torch
from torchvision.ops import box_iou

from landmarks.detect.infer import predict
from landmarks.detect.metrics import METRIC_NAMES
from landmarks.detect.model import build_model
from landmarks.detect.train import fit

torch.set_num_threads(1)
H, W = 64, 128
# A reduced config for 64 x 128 images: smaller anchors, few proposals and RoI samples (fast on one core).
TINY = dict(
    min_size=H, max_size=W, anchor_sizes=(8, 16, 32, 64, 128),
    rpn_pre_nms_top_n_train=200, rpn_pre_nms_top_n_test=100, rpn_post_nms_top_n_train=100,
    rpn_post_nms_top_n_test=50, rpn_batch_size_per_image=64, box_batch_size_per_image=8,
    box_detections_per_img=10,
)


def planted(rng, empty=False):
    """Dark noise with one bright rectangle of random size and place; its mask is the ground truth."""
    image = rng.integers(0, 80, (H, W, 3), dtype=np.uint8)
    if empty:
        return image, np.zeros((0, H, W), bool)
    h, w = rng.integers(16, 32), rng.integers(20, 48)
    y0, x0 = rng.integers(0, H - h), rng.integers(0, W - w)
    image[y0 : y0 + h, x0 : x0 + w] = (230, 200, 40)
    mask = np.zeros((1, H, W), bool)
    mask[0, y0 : y0 + h, x0 : x0 + w] = True
    return image, mask


def box_of(mask):
    ys, xs = np.nonzero(mask)
    return torch.tensor([[xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]], dtype=torch.float32)


@pytest.mark.slow  # seconds each on 2 cores: CI, not the fast lane
def test_learns_a_planted_rectangle():
    rng = np.random.default_rng(0)
    train = [planted(rng) for _ in range(24)]
    test = [planted(rng) for _ in range(16)]
    torch.manual_seed(0)
    model = build_model(box_score_thresh=0.0, **TINY)  # score_thresh 0: always a top detection to score
    state = fit(model, train, epochs=3, batch_size=2, lr=0.0025, warmup_iters=10, seed=0, device="cpu", progress=False,
                precision="float32", channels_last=False)
    losses = [h["loss"] for h in state["history"]]
    assert losses[-1] < 0.5 * losses[0], losses

    detections = predict(model, [image for image, _ in test], precision="float32")
    top_iou = [box_iou(torch.from_numpy(d.boxes[:1]), box_of(m[0])).item() if len(d) else 0.0
               for d, (_, m) in zip(detections, test)]
    # Chance: a uniformly random box in the image, averaged over many draws per test image.
    r = np.random.default_rng(1)
    xs, ys = np.sort(r.uniform(0, W, (200, 2)), 1), np.sort(r.uniform(0, H, (200, 2)), 1)
    random_boxes = torch.tensor(np.stack([xs[:, 0], ys[:, 0], xs[:, 1], ys[:, 1]], 1), dtype=torch.float32)
    chance = np.mean([box_iou(random_boxes, box_of(m[0])).mean().item() for _, m in test])
    assert np.mean(top_iou) > chance + 0.1, (np.mean(top_iou), chance)
    assert np.median(top_iou) > 2 * chance, (np.median(top_iou), chance)


# bfloat16 is exact-deterministic too, emulated where the CPU lacks it (only slower)
@pytest.mark.slow  # seconds each on 2 cores: CI, not the fast lane
@pytest.mark.parametrize("precision, channels_last", [("float32", False), ("bfloat16", True)])
def test_resume_gives_the_same_weights_as_an_uninterrupted_run(precision, channels_last):
    rng = np.random.default_rng(1)
    train = [planted(rng) for _ in range(3)] + [planted(rng, empty=True)]  # a negative image too
    val = [planted(rng) for _ in range(2)]
    settings = dict(epochs=3, batch_size=2, lr=0.002, warmup_iters=3, lr_steps=(2,), seed=5, device="cpu",
                    progress=False, precision=precision, channels_last=channels_last)

    torch.manual_seed(0)
    model = build_model(**TINY)
    saved = {}
    final = fit(model, train, val, on_epoch=lambda epoch, state: saved.setdefault(epoch, state), **settings)
    assert sorted(saved) == [1, 2, 3] and final["epoch"] == 3
    assert set(METRIC_NAMES) <= set(final["metrics"]) and len(final["history"]) == 3

    torch.manual_seed(123)  # a differently initialised model: everything must come from the state
    resumed_model = build_model(**TINY)
    torch.rand(7)  # and a disturbed global generator
    buffer = io.BytesIO()  # the state goes through a checkpoint file, as the caller will store it
    torch.save(saved[2], buffer)
    buffer.seek(0)
    checkpoint = torch.load(buffer, weights_only=True)
    resumed = fit(resumed_model, train, val, resume_state=checkpoint, **settings)

    assert resumed["history"] == final["history"]
    for key, value in final["model"].items():
        assert torch.equal(resumed["model"][key], value), key
    assert torch.equal(resumed["rng"]["torch"], final["rng"]["torch"])
    # Resuming under other settings is refused rather than silently mixing two runs.
    with pytest.raises(ValueError, match="lr"):
        fit(resumed_model, train, val, resume_state=saved[2], **dict(settings, lr=0.01))
    other = "float32" if precision == "bfloat16" else "bfloat16"
    with pytest.raises(ValueError, match="precision"):
        fit(resumed_model, train, val, resume_state=saved[2], **dict(settings, precision=other))
    assert final["config"]["precision"] == precision
