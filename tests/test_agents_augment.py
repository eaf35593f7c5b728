"""Random-shift augmentation of the imitation minibatches (falter_gym.agents.augment)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from falter_gym.agents.augment import random_shift, shifted, shifted_gather
from falter_gym.agents.config import EnvSpec
from falter_gym.agents.policies import SB3Policy
from falter_gym.config import ConfigError
from tests.test_agents import HALL_ENV, imitate_cfg


def test_shifted_moves_each_image_by_its_offset_and_repeats_the_edges() -> None:
    """Hand-made 3 x 4 images: image 0 one row up (its last row repeated), image 1 one row down and two
    columns left (its first row and last column repeated); both channels of an image move together."""
    a = np.arange(3 * 4).reshape(1, 1, 3, 4)
    images = np.concatenate([np.concatenate([a, a + 100], 1), np.concatenate([a + 12, a + 112], 1)])
    out = shifted(images, np.array([1, -1]), np.array([0, 2]))
    assert out.shape == images.shape
    np.testing.assert_array_equal(out[0, 0], [[4, 5, 6, 7], [8, 9, 10, 11], [8, 9, 10, 11]])
    np.testing.assert_array_equal(out[1, 0], [[14, 15, 15, 15], [14, 15, 15, 15], [18, 19, 19, 19]])
    np.testing.assert_array_equal(out[:, 1], out[:, 0] + 100)
    np.testing.assert_array_equal(shifted(images, np.zeros(2, int), np.zeros(2, int)), images)
    np.testing.assert_array_equal(shifted_gather(images, np.array([1, -1]), np.array([0, 2])), out)


def test_shifted_equals_its_gather_reference_on_random_batches() -> None:
    """The sliced implementation and the per-pixel gather give the same images, offsets up to 3 px, on
    depth-like and map-like batches."""
    rng = np.random.default_rng(1)
    for shape in ((64, 1, 48, 64), (64, 3, 48, 48), (5, 2, 7, 9)):
        images = rng.integers(0, 256, shape, dtype=np.uint8)
        dy, dx = rng.integers(-3, 4, size=(2, shape[0]))
        np.testing.assert_array_equal(shifted(images, dy, dx), shifted_gather(images, dy, dx))


def test_random_shift_draws_every_offset_up_to_the_maximum_per_image_and_is_seeded() -> None:
    """Each image's offset is one of -2..2 along each axis (found back by matching the shifted copies of a
    pattern with no repeated pixels), all 25 offsets occur over 400 images, the same seed gives the same
    batch, and a maximum of 0 returns the batch itself."""
    base = np.arange(12 * 16, dtype=np.int64).reshape(1, 1, 12, 16)
    images = np.repeat(base, 400, 0)
    out = random_shift(images, 2, np.random.default_rng(5))
    offsets = set()
    for image in out:  # the pixel at (6, 8) (away from the edges) is input pixel (6 + dy, 8 + dx)
        dy, dx = divmod(int(image[0, 6, 8]) - int(base[0, 0, 6, 8]), 16)
        dy, dx = (dy + 1, dx - 16) if dx > 8 else (dy, dx)
        np.testing.assert_array_equal(image, shifted(base, np.array([dy]), np.array([dx]))[0])
        offsets.add((dy, dx))
    assert offsets == {(dy, dx) for dy in range(-2, 3) for dx in range(-2, 3)}
    np.testing.assert_array_equal(out, random_shift(images, 2, np.random.default_rng(5)))
    assert random_shift(images, 0, np.random.default_rng(5)) is images
    with pytest.raises(ValueError, match="max_shift -1"):
        random_shift(images, -1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="batch, channels, height, width"):
        random_shift(images[0], 1, np.random.default_rng(0))


def test_fitting_sees_shifted_images_and_the_held_out_error_unshifted_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A BC run with augment_shift 2: the minibatches' depth images are the dataset's shifted by at most
    2 px (most of those that a shift changes moved), the held-out error's inputs are the dataset's own; the run is seeded (the
    same config gives the same weights) and ends elsewhere than the unshifted run."""
    from falter_gym.agents import imitate as imitate_module
    from falter_gym.agents.evaluation import make_env

    calls: list[tuple[int, np.ndarray, np.ndarray]] = []  # (shift, the dataset's images, the input's)
    real = imitate_module.obs_tensors

    def spy(data, idx, norm, device, k=1, shift=0, rng=None):  # type: ignore[no-untyped-def]
        out = real(data, idx, norm, device, k, shift, rng)
        calls.append((shift, data.depth[idx], out["depth"].numpy()))
        return out

    monkeypatch.setattr(imitate_module, "obs_tensors", spy)
    weights = []
    for name, shift in (("a", 2), ("b", 2), ("c", 0)):
        calls.clear()
        path = imitate_module.imitate(imitate_cfg(tmp_path, name=name, epochs=2, augment_shift=shift))
        env = make_env(EnvSpec(**HALL_ENV))
        weights.append({k: v.numpy().copy() for k, v in SB3Policy.load(path, env).model.policy.state_dict().items()})
        env.close()
        fits = [(given, seen) for s, given, seen in calls if s == 2]
        assert len(fits) == (len(calls) - sum(s == 0 for s, _, _ in calls)) and (shift == 0) == (not fits)
        assert all(np.array_equal(given, seen) for s, given, seen in calls if s == 0)
        assert any(s == 0 for s, _, _ in calls)  # the held-out errors
        for given, seen in fits[:3]:
            options = np.stack([shifted(given, np.full(len(given), dy), np.full(len(given), dx))
                                for dy in range(-2, 3) for dx in range(-2, 3)])  # fmt: skip
            assert np.all(np.any(np.all(options == seen[None], axis=(2, 3, 4)), axis=0))
            movable = np.any(options != given[None], axis=(0, 2, 3, 4))  # not all 25 shifts the same image
            moved = np.any(given != seen, axis=(1, 2, 3))
            assert movable.sum() >= 8 and moved[movable].mean() > 0.5 and not moved[~movable].any()
    assert weights[0].keys() == weights[2].keys()
    for key in weights[0]:
        np.testing.assert_array_equal(weights[0][key], weights[1][key])
    assert any(not np.array_equal(weights[0][key], weights[2][key]) for key in weights[0])
    with pytest.raises(ConfigError, match="augment_shift"):
        imitate_cfg(tmp_path, augment_shift=9)
