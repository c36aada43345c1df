"""fit: a tiny from-scratch detector learns a planted rectangle; a resumed run equals an uninterrupted one; the
cosine schedule, the early-stopping rule and its weights, the augmentation's per-sample generators; mAP per
condition."""

import io
import math

import numpy as np
import pytest
import torch
from confs import step_guards
from torchvision.ops import box_iou

import landmarks.detect.train as train_module
from landmarks.detect.augment import PhotometricAugmentation, augment
from landmarks.detect.infer import predict
from landmarks.detect.metrics import METRIC_NAMES, mean_average_precision_by
from landmarks.detect.model import build_model
from landmarks.detect.train import _cosine_factor, _Samples, augmentation_rng, early_stop, fit
from landmarks.types.detections import Detections

H, W = 64, 128
# A reduced config for 64 x 128 images: smaller anchors, few proposals and RoI samples (fast on one core).
TINY = dict(
    min_size=H, max_size=W, anchor_sizes=(8, 16, 32, 64, 128),
    rpn_pre_nms_top_n_train=200, rpn_pre_nms_top_n_test=100, rpn_post_nms_top_n_train=100,
    rpn_post_nms_top_n_test=50, rpn_batch_size_per_image=64, box_batch_size_per_image=8,
    box_detections_per_img=10,
)
# Today's default schedule: warm-up then steps, no early stopping (conf/train.yaml).
STEP = {"lr_schedule": "step", "early_stop_patience": 0, "early_stop_metric": "segm_map", **step_guards()}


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
                precision="float32", channels_last=False, **STEP)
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
                    progress=False, precision=precision, channels_last=channels_last, **STEP)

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


def test_cosine_schedule_warms_up_then_decays_to_zero_over_all_iterations():
    f = _cosine_factor(10, 110)  # 10 warm-up iterations, 100 of decay
    assert f(0) == pytest.approx(1e-3) and f(5) == pytest.approx(1e-3 + (1 - 1e-3) * 0.5)
    assert f(10) == pytest.approx(1.0)
    assert f(35) == pytest.approx(0.5 * (1 + math.cos(math.pi / 4)))
    assert f(60) == pytest.approx(0.5) and f(110) == pytest.approx(0.0, abs=1e-12) and f(500) == pytest.approx(0.0)
    assert _cosine_factor(10, 5)(7) == pytest.approx(1e-3 + (1 - 1e-3) * 0.7)  # all warm-up
    assert _cosine_factor(10, 5)(20) == 1.0


def test_early_stop_rule_on_a_planted_history():
    history = [0.1, 0.3, 0.2, 0.3, 0.25]  # best at index 1; a later equal value is no improvement
    assert early_stop(history[:4], 3) == (1, False)  # two epochs without improvement
    assert early_stop(history, 3) == (1, True)  # three
    assert early_stop(history, 0) == (1, False)  # patience 0: off
    assert early_stop([0.1, 0.2, 0.3], 1) == (2, False) and early_stop([], 2) == (None, False)


def test_each_sample_is_augmented_by_its_own_seed_epoch_and_index():
    aug = PhotometricAugmentation(
        exposure_p=1.0, exposure_gain=(0.2, 2.0), gamma_p=0.5, gamma=(0.67, 1.5), temperature_p=0.5,
        temperature=(-0.3, 0.3), blur_p=0.0, blur_sigma=(0.3, 1.5), motion_blur_p=0.0, motion_blur_length=(3, 9),
        noise_p=0.5, shot_noise=(0.0, 0.05), read_noise=(0.0, 0.03), flip_p=0.5)
    rng = np.random.default_rng(3)
    samples = [planted(rng) for _ in range(3)]
    ds = _Samples(samples, aug, seed=4)
    ds.epoch = 2
    image, masks = ds.sample(1)
    want = augment(*samples[1], aug, np.random.default_rng(np.random.SeedSequence([4, 2, 1])))
    assert np.array_equal(image, want[0]) and np.array_equal(masks, want[1])
    again = augment(*samples[1], aug, augmentation_rng(4, 2, 1))
    assert np.array_equal(image, again[0])
    ds.epoch = 3  # another epoch, another draw of the same sample
    assert not np.array_equal(ds.sample(1)[0], image)
    assert np.array_equal(_Samples(samples).sample(1)[0], samples[1][0])  # no augmentation: as given


@pytest.mark.slow  # seconds on 2 cores: CI, not the fast lane
def test_early_stopping_stops_at_the_planted_epoch_and_returns_the_best_weights(monkeypatch):
    # The validation metric is planted: segm_map rises to epoch 2, then falls; patience 2 stops after epoch 4.
    planted_map = iter([0.2, 0.5, 0.4, 0.45, 0.9, 0.9])
    real = train_module.mean_average_precision
    monkeypatch.setattr(train_module, "mean_average_precision",
                        lambda d, t: {**real(d, t), "segm_map": next(planted_map)})
    augmented = []  # every image the augmentation sees: training images only
    monkeypatch.setattr(train_module, "augment",
                        lambda image, masks, p, rng: (augmented.append(image), augment(image, masks, p, rng))[1])
    aug = PhotometricAugmentation(
        exposure_p=1.0, exposure_gain=(0.5, 1.5), gamma_p=0.0, gamma=(1.0, 1.0), temperature_p=0.0,
        temperature=(0.0, 0.0), blur_p=0.0, blur_sigma=(0.0, 0.0), motion_blur_p=0.0, motion_blur_length=(1, 1),
        noise_p=0.0, shot_noise=(0.0, 0.0), read_noise=(0.0, 0.0), flip_p=0.5)
    rng = np.random.default_rng(2)
    train, val = [planted(rng) for _ in range(2)], [planted(rng)]
    settings = {"epochs": 6, "batch_size": 2, "lr": 0.002, "warmup_iters": 1, "seed": 1, "device": "cpu",
                "progress": False, "precision": "float32", "channels_last": False, "lr_schedule": "cosine",
                "early_stop_patience": 2, "early_stop_metric": "segm_map", "augmentation": aug,
                **step_guards()}
    torch.manual_seed(0)
    model = build_model(**TINY)
    saved = {}
    final = fit(model, train, val, on_epoch=lambda epoch, state: saved.setdefault(epoch, state), **settings)

    assert sorted(saved) == [1, 2, 3, 4]  # stopped after epoch 4: two epochs without beating epoch 2
    assert (final["best_epoch"], final["stopped_epoch"], final["model_epoch"], final["epoch"]) == (2, 4, 2, 4)
    assert final["metrics"] == final["history"][1] and len(final["history"]) == 4
    for key, value in saved[2]["model"].items():  # the best epoch's weights, returned and loaded into the model
        assert torch.equal(final["model"][key], value), key
        assert torch.equal(model.state_dict()[key].cpu(), value), key
    assert not torch.equal(saved[4]["model"]["roi_heads.box_predictor.cls_score.weight"],
                           saved[2]["model"]["roi_heads.box_predictor.cls_score.weight"])  # it did train on
    assert saved[4]["best"]["epoch"] == 2
    assert len(augmented) == 4 * len(train)
    assert all(not any(np.array_equal(a, v) for v, _ in val) for a in augmented)  # validation never augmented
    assert final["config"]["augmentation"]["flip_p"] == 0.5

    # A run resumed from the stopping epoch's checkpoint trains no further and returns the same best weights.
    resumed = fit(build_model(**TINY), train, val, resume_state=saved[4], **settings)
    assert resumed["stopped_epoch"] == 4 and resumed["model_epoch"] == 2
    assert all(torch.equal(resumed["model"][k], v) for k, v in saved[2]["model"].items())
    # Resuming under other augmentation settings, or more epochs of a cosine schedule, is refused.
    with pytest.raises(ValueError, match="augmentation"):
        fit(build_model(**TINY), train, val, resume_state=saved[3], **dict(settings, augmentation=None))
    with pytest.raises(ValueError, match="epochs"):
        fit(build_model(**TINY), train, val, resume_state=saved[3], **dict(settings, epochs=8))
    with pytest.raises(ValueError, match="early_stop_metric"):
        fit(build_model(**TINY), train, val, **dict(settings, early_stop_metric="accuracy"))


def test_map_per_condition_comes_from_each_conditions_images():
    rng = np.random.default_rng(5)
    targets = [planted(rng)[1] for _ in range(5)]
    labels = ["day", "night", "day", "night", "night"]
    # Perfect detections on the day images, none on the night images.
    preds = [Detections.from_masks(m, np.ones(len(m), np.float32)) if c == "day" else Detections.empty(H, W)
             for m, c in zip(targets, labels)]
    by = mean_average_precision_by(preds, targets, labels)
    assert list(by) == ["day", "night"]
    assert by["day"]["n_val"] == 2 and by["night"]["n_val"] == 3
    assert by["day"]["segm_map"] == pytest.approx(1.0) and by["day"]["bbox_map"] == pytest.approx(1.0)
    assert by["night"]["segm_map"] == pytest.approx(0.0) and by["night"]["bbox_map_50"] == pytest.approx(0.0)
    with pytest.raises(ValueError, match="labels"):
        mean_average_precision_by(preds, targets, labels[:-1])
