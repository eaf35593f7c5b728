"""A short version of ``benchmarks/soak.py``: a few thousand steps and over a hundred resets with random,
saturated and oscillating actions; no exception, no non-finite observation or reward, the copter never
outside the floor or inside a primitive without ``collision=True``, NaN actions raise."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

SOAK_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "soak.py"


@pytest.fixture(scope="module")
def soak():
    spec = importlib.util.spec_from_file_location("falter_soak", SOAK_PATH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["falter_soak"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    yield module
    sys.modules.pop("falter_soak", None)


def test_short_soak_finds_nothing(soak):
    res = soak.run_soak(n_steps=4000, min_resets=120, seed=7, nan_every=40)
    assert res.failures == []
    assert res.steps >= 4000 and res.resets >= 120
    assert res.nan_checks >= 3
    assert {k.split("/")[1] for k in res.episodes} == set(soak.PATTERNS)
    assert res.endings["collision"] > 0  # the patterns do reach walls, floor and ceiling
    # A short run cannot measure a 5 % trend; it only catches gross leaks (MiB per reset).
    assert res.rss_end - res.rss_warm < 20 * 2**20


def test_soak_checks_catch_a_copter_inside_a_wall(soak):
    """The soak's free-space check is not vacuous: a copter placed into a wall without a collision flag fails."""
    import gymnasium as gym

    env = gym.make("falter_gym/Rooms-v0")
    obs, info = env.reset(seed=3)
    probe = soak.make_probe(env)
    res = soak.SoakResult()
    wall = env.unwrapped.world.primitives.boxes[2]  # floor, ceiling, then the outer walls
    info = dict(info, position=np.array([wall[0], wall[1], 1.5]), collision=False)
    soak.check_step(env, probe, obs, 0.0, info, "planted", res)
    env.close()
    assert any("without collision=True" in msg for msg in res.failures)
