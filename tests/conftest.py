"""Shared fixtures: small custom worlds as text maps."""

from __future__ import annotations

import gymnasium as gym
import pytest

import falter_gym  # noqa: F401

#: A 12 m x 4.5 m hall, start on the left, goal on the right (cell 0.5 m). Interior x in [0.5, 11.5].
HALL = "\n".join(
    ["#" * 24] + ["#" + "." * 22 + "#"] * 3 + ["#.S" + "." * 18 + "G.#"] + ["#" + "." * 22 + "#"] * 3 + ["#" * 24]
)


@pytest.fixture
def hall_env():
    env = gym.make("falter_gym/Rooms-v0", scenario="map", map_text=HALL, map_cell_size=0.5).unwrapped
    env.reset(seed=0)
    yield env
    env.close()
