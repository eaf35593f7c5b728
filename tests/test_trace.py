"""The expert's per-step trace (falter_gym.baselines.trace, ``falter trace``)."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest

import falter_gym  # noqa: F401
from falter_gym.baselines import FalterExpert
from falter_gym.baselines.trace import TraceStep, contacts, disagreement, nearest_primitives, trace_episode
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


class Hover:
    """A scripted policy with SB3's predict: hover, yawing left at a fifth of the top rate."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):  # noqa: ANN001, ANN201
        return np.array([0.0, 0.0, 0.0, 0.2], np.float32), state


def test_a_shadow_trace_flies_the_policy_and_labels_it_as_the_expert_would() -> None:
    """With a policy the env flies the policy's actions (same poses as flying them by hand) and each step's
    expert action is what FalterExpert.predict gives on that same sequence of observations."""
    env = gym.make("falter_gym/Rooms-v0", max_episode_steps=40)
    expert = FalterExpert.from_env(env)
    steps, info = trace_episode(env, expert, 1_000_003, policy=Hover())
    obs, _ = env.reset(seed=1_000_003)
    labels, state, done, last = [], None, False, {}
    while not done:
        label, state = expert.predict(obs, state, episode_start=np.array([not labels]))
        labels.append(label)
        obs, _, terminated, truncated, last = env.step(np.array([0.0, 0.0, 0.0, 0.2], np.float32))
        done = terminated or truncated
    assert len(steps) == len(labels) == 40 and all(s.flown == pytest.approx((0.0, 0.0, 0.0, 0.2)) for s in steps)
    np.testing.assert_array_equal(np.array([s.action for s in steps], np.float32), np.array(labels))
    np.testing.assert_allclose(steps[-1].position, last["position"])
    np.testing.assert_allclose(steps[-1].position, info["position"])
    assert any(abs(s.action[0]) > 0.1 for s in steps)  # the expert wanted to go somewhere; hover did not
    assert "flown=[+0.00 +0.00 +0.00 +0.20]" in steps[0].line()
    env.close()


def test_disagreement_by_mode_is_hand_computed() -> None:
    """Two map steps, expert forward 1.0 and 0.5, flown 0 and 0.5: mean |diff| forward 0.5; one brake step,
    expert yaw 0.5, flown yaw -0.5: 1.0; unshadowed steps do not count."""

    def step(mode: str, action: tuple, flown: tuple | None) -> TraceStep:
        return TraceStep(0, (0.0, 0.0, 1.0), 0.0, mode, action, 0, 0.0, flown=flown)

    rows = disagreement(
        [
            step("map", (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)),
            step("brake", (0.0, 0.0, 0.0, 0.5), (0.0, 0.0, 0.0, -0.5)),
            step("map", (0.5, 0.0, 0.0, 0.0), (0.5, 0.0, 0.0, 0.0)),
            step("climb", (0.0, 0.0, 1.0, 0.0), None),
            step("climb", (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, -0.2, 0.0)),
            step("climb", (0.0, 0.0, -0.5, 0.0), (0.0, 0.0, -0.1, 0.0)),
            step("climb", (0.0, 0.0, 0.05, 0.0), (0.0, 0.0, 0.3, 0.0)),
        ]
    )
    assert [(r.mode, r.steps) for r in rows] == [("climb", 3), ("map", 2), ("brake", 1)]
    climb, map_, brake = rows
    assert map_.share == pytest.approx(2 / 6) and map_.mean_abs == pytest.approx((0.5, 0.0, 0.0, 0.0))
    assert brake.mean_abs == pytest.approx((0.0, 0.0, 0.0, 1.0))
    assert "map" in map_.line() and "33.3%" in map_.line()
    # Up commands: +1.0 flown -0.2 (opposite), -0.5 flown -0.1 (same sign), 0.05 (below UP_COMMAND_MIN: not counted).
    assert climb.mean_abs == pytest.approx((0.0, 0.0, (1.2 + 0.4 + 0.25) / 3, 0.0))
    assert (climb.up_steps, climb.up_agreement) == (2, pytest.approx(0.5))
    assert "up sign as the expert's in 50% of 2" in climb.line()
    assert map_.up_steps == 0 and np.isnan(map_.up_agreement) and "up sign" not in map_.line()


def test_contact_modes_are_hand_computed() -> None:
    """Two collided episodes end in climb and backtrack, one success ends in map (not counted); over the last
    2 steps of the collided ones the flown forward commands are 0.4, 0.6, 0.2, 0.2 (mean 0.35) and the
    expert's 0, 0, -0.3, -0.1 (mean -0.1); an unshadowed collision (the expert flew) does not count."""

    def step(mode: str, fwd: float, flown: float | None) -> TraceStep:
        return TraceStep(
            0, (0.0, 0.0, 1.0), 0.0, mode, (fwd, 0, 0, 0), 0, 0.0, flown=None if flown is None else (flown, 0, 0, 0)
        )

    episodes = [
        ([step("map", 1.0, 1.0), step("climb", 0.0, 0.4), step("climb", 0.0, 0.6)], True),
        ([step("map", 0.8, 0.1), step("map", -0.3, 0.2), step("backtrack", -0.1, 0.2)], True),
        ([step("map", 1.0, 1.0), step("map", 1.0, 0.0)], False),
        ([step("look", 0.0, None)], True),
    ]
    c = contacts(episodes, window=2)
    assert c.collisions == 2 and c.modes == (("backtrack", 1), ("climb", 1))
    assert c.flown_forward == pytest.approx(0.35) and c.expert_forward == pytest.approx(-0.1)
    assert "2 collisions; the expert's mode at the contact: backtrack 1, climb 1" in c.line()
    assert "last 2 steps: flown +0.35, the expert's -0.10" in c.line()
    none = contacts([(episodes[2][0], False)])
    assert none.collisions == 0 and np.isnan(none.flown_forward) and "mode at the contact: none" in none.line()


def test_trace_command_with_a_policy_prints_the_disagreement_by_mode(capsys) -> None:
    assert main(["trace", "1000003", "--every", "1000", "--policy", "random"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^\s+\d+ pos=.* flown=\[", out, flags=re.M)
    rows = re.findall(r"^  (\w+) +(\d+) steps \( *([0-9.]+)%\)  \|flown - expert\| = \[", out, flags=re.M)
    end = re.search(r"^end: \w+ after (\d+) steps", out, flags=re.M)
    assert rows and end and sum(int(n) for _, n, _ in rows) == int(end.group(1))
    collided = re.search(r"^end: collision", out, flags=re.M) is not None
    assert re.search(rf"^  {int(collided)} collisions; the expert's mode at the contact: ", out, flags=re.M)


def test_trace_command_over_several_episodes_sums_the_disagreement_over_them(capsys) -> None:
    """--episodes 2: seeds SEED and SEED + 1, each traced as alone, and one disagreement over both; the
    expert shadowing itself differs from itself nowhere, and its up commands agree with its own."""
    assert main(["trace", "1000004", "--every", "1000", "--policy", "expert"]) == 0
    alone = re.search(r"^end: \w+ after (\d+) steps", capsys.readouterr().out, flags=re.M)
    assert main(["trace", "1000003", "--episodes", "2", "--every", "1000", "--policy", "expert"]) == 0
    out = capsys.readouterr().out
    assert re.findall(r"^episode (\d+)$", out, flags=re.M) == ["1000003", "1000004"]
    ends = [int(n) for n in re.findall(r"^end: \w+ after (\d+) steps", out, flags=re.M)]
    assert len(ends) == 2 and alone and ends[1] == int(alone.group(1))
    assert f"over 2 episodes ({sum(ends)} steps)" in out
    rows = re.findall(
        r"^  (\w+) +(\d+) steps \( *[0-9.]+%\)  \|flown - expert\| = \[([0-9. ]+)\](.*)$", out, flags=re.M
    )
    assert sum(int(n) for _, n, _, _ in rows) == sum(ends)
    assert all(set(d.split()) == {"0.00"} for _, _, d, _ in rows)
    assert any("up sign" in up for *_, up in rows) and all("in 100% of" in up for *_, up in rows if up)
    with pytest.raises(SystemExit, match="--episodes 0: allowed values: 1 or more"):
        main(["trace", "1000003", "--episodes", "0"])
