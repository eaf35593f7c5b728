"""The expert's per-step trace (falter_gym.baselines.trace, ``falter trace``)."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest

import falter_gym  # noqa: F401
from falter_gym.baselines import FalterExpert
from falter_gym.baselines.trace import nearest_primitives, trace_episode
from falter_gym.cli import main
from falter_gym.envs.primitives import Kind, Primitives


def test_nearest_primitives_are_hand_computed_surface_distances() -> None:
    """From (0, 0, 1): a box centred 2 m ahead with 0.5 m half extents is 1.5 m away; turned by 90 deg, a
    0.2 x 1.0 m box at x = 3 m reaches 1.0 m towards the point (2 m away); a pillar of radius 0.25 m at
    y = 3 m is 2.75 m away; walls and floor keep id -1."""
    prims = Primitives()
    prims.add_box((2.0, 0.0, 1.0), (0.5, 0.5, 1.0), Kind.BOX, obstacle_id=4)
    prims.add_box((3.0, 0.0, 1.0), (0.2, 1.0, 1.0), Kind.WALL, yaw=np.pi / 2)
    prims.add_cylinder((0.0, 3.0, 1.5), 0.25, 1.5, Kind.PILLAR, obstacle_id=7)
    near = nearest_primitives(prims, np.array([0.0, 0.0, 1.0]))
    assert [(k, i) for _, k, i in near] == [("box", 4), ("wall", -1), ("pillar", 7)]
    assert [d for d, _, _ in near] == pytest.approx([1.5, 2.0, 2.75])
    assert len(nearest_primitives(prims, np.zeros(3), count=1)) == 1


def test_a_trace_flies_what_predict_flies() -> None:
    """The trace's actions are FalterExpert.predict's on the same episode, and its poses the env's."""
    env = gym.make("falter_gym/Rooms-v0", max_episode_steps=60)
    expert = FalterExpert.from_env(env)
    steps, info = trace_episode(env, expert, 1_000_003)
    obs, _ = env.reset(seed=1_000_003)
    actions, state, done, last = [], None, False, {}
    while not done:
        action, state = expert.predict(obs, state, episode_start=np.array([not actions]))
        actions.append(action)
        obs, _, terminated, truncated, last = env.step(action)
        done = terminated or truncated
    assert len(steps) == len(actions) and [s.step for s in steps] == list(range(len(steps)))
    np.testing.assert_array_equal(np.array([s.action for s in steps], np.float32), np.array(actions))
    np.testing.assert_allclose(steps[-1].position, last["position"])
    np.testing.assert_allclose(steps[-1].position, info["position"])
    assert {s.mode for s in steps} <= {"plan", "map", "brake", "climb", "look", "backtrack", "goal", "route"}
    assert any(s.path for s in steps if s.mode == "map")  # map paths in world coordinates
    env.close()


def test_trace_command_prints_every_nth_step_and_the_end(capsys) -> None:
    assert main(["trace", "1000003", "--every", "25"]) == 0
    out = capsys.readouterr().out
    steps = [int(m) for m in re.findall(r"^ *(\d+) pos=", out, flags=re.M)]
    end = re.search(r"^end: (success|collision|timeout) after (\d+) steps", out, flags=re.M)
    assert end and steps[:2] == [0, 25] and steps[-1] == int(end.group(2)) - 1
    assert all(s % 25 == 0 for s in steps[:-1])
    assert len(re.findall(r"^  [0-9.]+ m from a \w+ \(obstacle -?\d+\)$", out, flags=re.M)) == 3
