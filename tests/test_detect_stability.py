"""The training's step guards (issue 29): gradient-norm clipping, the loss-spike guard, and a from-scratch training
that used to diverge within three steps, over ten seeds in both precisions."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from confs import step_guards
from test_detect_folds import SPEC, settings
from test_detect_pooled import world
from test_detect_train import STEP, TINY, planted

from landmarks.detect.detector import DetectorSpec, build_detector
from landmarks.detect.model import build_model
from landmarks.detect.pooled import pooled_samples
from landmarks.detect.train import StepGuard, fit, split_train_val


def test_the_guard_skips_non_finite_losses_and_spikes_over_the_recent_median():
    guard = StepGuard(spike_factor=10.0, spike_window=4, max_skipped_steps=2)
    assert guard.spike(float("nan")) and guard.spike(float("inf"))
    assert not guard.spike(1e6)  # no reference yet: only non-finite losses are judged
    for loss in (4.0, 2.0, 3.0, 100.0):  # the window holds 4; the median of (4, 2, 3, 100) is 3.5
        guard.accept(loss)
    assert not guard.spike(35.0) and guard.spike(35.1)
    guard.accept(1.0)  # the window slides: (2, 3, 100, 1), median 2.5
    assert guard.recent == [2.0, 3.0, 100.0, 1.0] and guard.spike(25.1) and not guard.spike(25.0)
    assert not guard.skip() and not guard.skip() and guard.skip()  # the third in a row is one too many
    guard.accept(2.0)
    assert guard.in_a_row == 0 and not guard.skip()
    off = StepGuard(spike_factor=0.0, spike_window=4, max_skipped_steps=0)
    for loss in (1.0,) * 5:
        off.accept(loss)
    assert not off.spike(1e9) and off.spike(float("nan")) and off.skip()
    for bad in (dict(spike_factor=1.0), dict(spike_factor=-2.0), dict(spike_window=0), dict(max_skipped_steps=-1)):
        with pytest.raises(ValueError):
            StepGuard(**{"spike_factor": 10.0, "spike_window": 4, "max_skipped_steps": 2, **bad})


def _poisoned(model, bad_steps: set[int]):
    """``model`` whose training losses are NaN at the given steps (counted from 0), as a diverging step gives."""
    forward, step = model.forward, {"n": 0}

    def poisoned(images, targets=None):
        losses = forward(images, targets)
        if model.training:
            if step["n"] in bad_steps:
                losses = {k: v * float("nan") for k, v in losses.items()}
            step["n"] += 1
        return losses

    model.forward = poisoned
    return model


def _fit_settings(**overrides) -> dict:
    base = dict(epochs=2, batch_size=2, lr=0.0025, warmup_iters=2, seed=0, device="cpu", progress=False,
                precision="float32", channels_last=False, **STEP)
    return {**base, **overrides}


def test_a_non_finite_step_is_skipped_and_training_goes_on():
    rng = np.random.default_rng(0)
    train = [planted(rng) for _ in range(6)]  # 3 steps per epoch
    torch.manual_seed(0)
    state = fit(_poisoned(build_model(**TINY), {1, 4}), train, **_fit_settings())
    assert [h["skipped_steps"] for h in state["history"]] == [1, 1]
    assert all(math.isfinite(h["loss"]) for h in state["history"])
    assert all(torch.isfinite(v).all() for v in state["model"].values() if v.is_floating_point())
    assert state["guard"]["in_a_row"] == 0 and len(state["guard"]["recent"]) == 4


def test_more_skipped_steps_in_a_row_than_allowed_is_a_diverged_run():
    rng = np.random.default_rng(0)
    train = [planted(rng) for _ in range(6)]
    torch.manual_seed(0)
    with pytest.raises(FloatingPointError, match=r"diverged at epoch 1, iteration 2: 3 steps in a row skipped"):
        fit(_poisoned(build_model(**TINY), {0, 1, 2}), train, **_fit_settings(max_skipped_steps=2))
    torch.manual_seed(0)
    with pytest.raises(FloatingPointError, match="iteration 0: 1 steps in a row"):  # 0: the old behaviour
        fit(_poisoned(build_model(**TINY), {0}), train, **_fit_settings(max_skipped_steps=0))


def test_clipping_bounds_the_first_update_and_counts_the_clipped_steps():
    rng = np.random.default_rng(1)
    train = [planted(rng) for _ in range(2)]  # one step
    torch.manual_seed(0)
    model = build_model(**TINY)
    before = {k: v.detach().clone() for k, v in model.named_parameters() if v.requires_grad}
    clip, lr, wd = 0.5, 0.0025, 1e-4
    state = fit(model, train, **_fit_settings(epochs=1, grad_clip_norm=clip, lr=lr))
    assert state["history"][0]["clipped_steps"] == 1 and state["history"][0]["grad_norm_max"] > clip
    # SGD's first step moves the weights by lr0 * (clipped gradient + weight decay * w), lr0 the warm-up's start
    lr0 = lr * 1e-3
    step = math.sqrt(sum(float((state["model"][k] - v).pow(2).sum()) for k, v in before.items()))
    w = math.sqrt(sum(float(v.pow(2).sum()) for v in before.values()))
    assert lr0 * (clip - wd * w) * 0.99 <= step <= lr0 * (clip + wd * w) * 1.01, (step, lr0 * clip, lr0 * wd * w)


def test_under_the_cap_nothing_changes_bitwise():
    """A cap above every step's gradient norm gives exactly the weights of no cap: the guards cost the default
    trainings nothing."""
    rng = np.random.default_rng(2)
    train = [planted(rng) for _ in range(4)]
    runs = []
    for clip in (0.0, 1e12):
        torch.manual_seed(0)
        runs.append(fit(build_model(**TINY), train, **_fit_settings(grad_clip_norm=clip, spike_factor=1e6)))
    assert runs[1]["history"][-1]["clipped_steps"] == 0
    assert all(torch.equal(runs[0]["model"][k], v) for k, v in runs[1]["model"].items())


@pytest.mark.slow  # about three minutes on one core (bfloat16 is emulated where the CPU lacks it): CI, not the fast lane
@pytest.mark.parametrize("precision", ["float32", "bfloat16"])
def test_the_from_scratch_training_that_diverged_finishes_for_ten_seeds(tmp_path, precision):
    """The pooled test's from-scratch detector (issue 29: loss 5.2, 4.7, 2426, NaN at its fourth step without the
    guards, for most seeds and either thread count) trains on for every seed with conf's guards. bfloat16 (forced,
    whatever this CPU's kernels) runs the first epoch, where the runs diverged, without validation: emulated, it is
    ten times slower."""
    sources = [world(tmp_path, n, v) for n, v in (("a", 0), ("b", 80))]
    samples, _ = pooled_samples(sources, "optflow")
    train_idx, val_idx = split_train_val(len(samples), 0.34, 0)
    full = precision == "float32"
    for seed in range(10):
        model = build_detector(DetectorSpec(SPEC.builder, None, seed))
        kwargs = settings(tmp_path, precision=precision, epochs=2 if full else 1).fit_kwargs()
        state = fit(model, [samples[i] for i in train_idx], [samples[i] for i in val_idx] if full else [],
                    **{**kwargs, "seed": seed, "progress": False})
        assert all(math.isfinite(h["loss"]) for h in state["history"]), (seed, state["history"])
        assert all(torch.isfinite(v).all() for v in state["model"].values() if v.is_floating_point()), seed
        assert state["config"]["precision"] == precision
    assert step_guards()["grad_clip_norm"] > 0
