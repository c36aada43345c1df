"""augment: deterministic per generator state; photometric effects leave the masks alone, the flip moves them with
the image; each effect changes the image in its stated direction."""

import dataclasses

import numpy as np
import pytest

from landmarks.detect.augment import PhotometricAugmentation, augment

H, W = 24, 40
# Every effect off; each test turns on what it checks.
OFF = PhotometricAugmentation(
    exposure_p=0.0, exposure_gain=(0.125, 2.0), gamma_p=0.0, gamma=(0.67, 1.5), temperature_p=0.0,
    temperature=(-0.3, 0.3), blur_p=0.0, blur_sigma=(0.3, 1.5), motion_blur_p=0.0, motion_blur_length=(3, 9),
    noise_p=0.0, shot_noise=(0.0, 0.05), read_noise=(0.0, 0.03), flip_p=0.0,
)
ALL = dataclasses.replace(OFF, exposure_p=1.0, gamma_p=1.0, temperature_p=1.0, blur_p=1.0, motion_blur_p=1.0,
                          noise_p=1.0, flip_p=0.5)


def sample(seed=0):
    """A textured image and an asymmetric L-shaped mask plus a second small one near the left edge."""
    rng = np.random.default_rng(seed)
    image = rng.integers(40, 200, (H, W, 3), dtype=np.uint8)
    masks = np.zeros((2, H, W), bool)
    masks[0, 4:18, 6:10] = True
    masks[0, 14:18, 6:20] = True
    masks[1, 2:5, 1:3] = True
    return image, masks


def run(params, seed, image=None, masks=None):
    if image is None:
        image, masks = sample()
    return augment(image, masks, params, np.random.default_rng(seed))


def test_the_same_generator_state_gives_the_same_output_another_differs():
    a_img, a_masks = run(ALL, 7)
    b_img, b_masks = run(ALL, 7)
    assert np.array_equal(a_img, b_img) and np.array_equal(a_masks, b_masks)
    c_img, _ = run(ALL, 8)
    assert not np.array_equal(a_img, c_img)
    assert a_img.dtype == np.uint8 and a_img.shape == (H, W, 3) and a_masks.dtype == bool


def test_with_every_effect_off_the_sample_comes_back_unchanged_and_the_inputs_are_not_modified():
    image, masks = sample()
    kept = image.copy(), masks.copy()
    out, out_masks = run(OFF, 0, image, masks)
    assert np.array_equal(out, image) and np.array_equal(out_masks, masks)
    run(ALL, 0, image, masks)
    assert np.array_equal(image, kept[0]) and np.array_equal(masks, kept[1])


def test_photometric_effects_never_move_the_masks():
    photometric = dataclasses.replace(ALL, flip_p=0.0)
    image, masks = sample()
    for seed in range(10):
        out, out_masks = run(photometric, seed, image, masks)
        assert np.array_equal(out_masks, masks)
        assert not np.array_equal(out, image)  # and the image did change


def test_the_flip_mirrors_image_and_masks_together():
    flip = dataclasses.replace(OFF, flip_p=1.0)
    image, masks = sample()
    out, out_masks = run(flip, 0, image, masks)
    assert np.array_equal(out, image[:, ::-1]) and np.array_equal(out_masks, masks[:, :, ::-1])
    # The L's foot pointed right; mirrored it points left, ending at column W - 1 - 6.
    assert out_masks[0, 16, W - 20 : W - 6].all() and not out_masks[0, 16, : W - 20].any()
    assert out_masks[1, 3, W - 3 : W - 1].all()  # the left-edge mask is now at the right edge
    # Flip + photometric: the masks are exactly the flipped ones, whatever else happened.
    for seed in range(10):
        out, out_masks = run(dataclasses.replace(ALL, flip_p=1.0), seed, image, masks)
        assert np.array_equal(out_masks, masks[:, :, ::-1])


def test_exposure_down_darkens_and_up_brightens():
    image, masks = sample()
    dark, _ = run(dataclasses.replace(OFF, exposure_p=1.0, exposure_gain=(0.25, 0.25)), 0, image, masks)
    bright, _ = run(dataclasses.replace(OFF, exposure_p=1.0, exposure_gain=(1.5, 1.5)), 0, image, masks)
    assert np.allclose(dark.astype(float), np.round(image * 0.25), atol=1)  # a plain gain of 1/4
    assert dark.mean() < 0.3 * image.mean() and bright.mean() > 1.3 * image.mean()


def test_noise_raises_the_variance_of_a_flat_image_more_where_it_is_brighter():
    noisy = dataclasses.replace(OFF, noise_p=1.0, shot_noise=(0.05, 0.05), read_noise=(0.0, 0.0))
    masks = np.zeros((0, 64, 64), bool)
    grey = lambda v: np.full((64, 64, 3), v, np.uint8)
    flat, _ = run(noisy, 0, grey(128), masks)
    assert flat.std() > 5.0 and grey(128).std() == 0
    dim, _ = run(noisy, 0, grey(32), masks)
    # Shot noise: the standard deviation goes as sqrt(signal), 4x the signal ~ 2x the deviation.
    assert 1.6 < flat.astype(float).std() / dim.astype(float).std() < 2.4
    read_only = dataclasses.replace(noisy, shot_noise=(0.0, 0.0), read_noise=(0.02, 0.02))
    black, _ = run(read_only, 0, grey(0), masks)
    assert black.mean() > 0.5  # read noise shows even in the dark (clipped at 0, so the mean rises)


def test_colour_temperature_moves_red_against_blue_in_the_stated_direction():
    image = np.full((16, 16, 3), 100, np.uint8)
    masks = np.zeros((0, 16, 16), bool)
    ratio = lambda im: im[..., 0].mean() / im[..., 2].mean()
    warm, _ = run(dataclasses.replace(OFF, temperature_p=1.0, temperature=(0.2, 0.2)), 0, image, masks)
    cool, _ = run(dataclasses.replace(OFF, temperature_p=1.0, temperature=(-0.2, -0.2)), 0, image, masks)
    assert ratio(warm) == pytest.approx(np.exp(0.4), rel=0.02) and ratio(cool) == pytest.approx(np.exp(-0.4), rel=0.02)
    assert np.array_equal(warm[..., 1], image[..., 1])  # green is the reference


def test_gamma_above_one_darkens_the_mid_tones_and_blur_smooths():
    image, masks = sample()
    dark, _ = run(dataclasses.replace(OFF, gamma_p=1.0, gamma=(1.5, 1.5)), 0, image, masks)
    assert dark.mean() < image.mean()
    blurred, _ = run(dataclasses.replace(OFF, blur_p=1.0, blur_sigma=(1.5, 1.5)), 0, image, masks)
    dx = lambda im: np.abs(np.diff(im.astype(float), axis=1)).mean()
    assert dx(blurred) < 0.5 * dx(image)
    # Motion blur is horizontal: rows of constant colour (horizontal stripes) come through untouched, vertical
    # stripes are smeared.
    motion = dataclasses.replace(OFF, motion_blur_p=1.0, motion_blur_length=(7, 7))
    stripes = np.zeros((H, W, 3), np.uint8)
    stripes[::2] = 200
    along, _ = run(motion, 0, stripes, masks)
    across, _ = run(motion, 0, np.ascontiguousarray(stripes.transpose(1, 0, 2)), np.zeros((0, W, H), bool))
    assert np.array_equal(along, stripes)
    assert np.ptp(across[H // 2, 5:-5, 0]) < 0.3 * 200


def test_the_effects_apply_with_their_probability():
    half = dataclasses.replace(OFF, exposure_p=0.5, exposure_gain=(0.5, 0.5))
    image, masks = sample()
    changed = [not np.array_equal(run(half, seed, image, masks)[0], image) for seed in range(200)]
    assert 0.4 < np.mean(changed) < 0.6


def test_bad_settings_and_samples_are_refused():
    with pytest.raises(ValueError, match="flip_p"):
        dataclasses.replace(OFF, flip_p=1.5)
    with pytest.raises(ValueError, match="gamma"):
        dataclasses.replace(OFF, gamma=(1.5, 0.5))
    with pytest.raises(ValueError, match="masks"):
        augment(np.zeros((H, W, 3), np.uint8), np.zeros((1, H, W + 1), bool), OFF, np.random.default_rng(0))


def test_of_reads_the_conf_block_and_enabled_false_is_none():
    block = {f.name: (list(v) if isinstance(v, tuple) else v) for f in dataclasses.fields(OFF)
             for v in [getattr(OFF, f.name)]}
    assert PhotometricAugmentation.of({**block, "enabled": False}) is None
    assert PhotometricAugmentation.of({**block, "enabled": True}) == OFF
