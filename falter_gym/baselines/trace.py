"""Per-step traces of the expert's decisions in one episode, for diagnosing a failure (``falter trace``).

Each step records what the planner chose (``PlanResult.mode`` and ``extra``: why it braked, the tube
clearance, the height band), the memory's band and margin, and the first vertices of its map path, moved
from the odometry frame to the world frame (the known floor map fixes the offset). The end names the
primitives nearest the final position (what a collision touched).

With a ``policy`` (anything with SB3's ``predict``, a learned agent, say) the policy flies the episode and
the expert plans alongside on the same observations, as a shadow: each step records the policy's action
beside the expert's decision (what a DAgger round labels it with), and :func:`disagreement` sums where
they differ by the expert's mode.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from falter_gym.baselines.expert import FalterExpert
from falter_gym.envs.primitives import Primitives, primitive_distances


@dataclass(frozen=True)
class TraceStep:
    """One step: the world pose after it (position [m], yaw [deg]) and the expert's decision before it."""

    step: int
    position: tuple[float, float, float]
    yaw_deg: float
    mode: str
    action: tuple[float, ...]
    band: int
    margin: float
    extra: dict[str, Any] = field(default_factory=dict)
    path: tuple[tuple[float, float], ...] = ()
    """The first vertices of the map path in the world frame [m] (empty without a path or floor map)."""
    flown: tuple[float, ...] | None = None
    """The action flown when a policy flew the episode (the expert only shadowed it), else None."""

    def line(self) -> str:
        """The step as one line of text."""
        extra = {k: round(v, 2) if isinstance(v, float) else v for k, v in self.extra.items()}
        path = " ".join(f"({x:.2f},{y:.2f})" for x, y in self.path)
        x, y, z = self.position
        action = " ".join(f"{a:+.2f}" for a in self.action)
        flown = "" if self.flown is None else " flown=[" + " ".join(f"{a:+.2f}" for a in self.flown) + "]"
        return (
            f"{self.step:4d} pos=({x:6.2f},{y:6.2f},{z:4.2f}) yaw={self.yaw_deg:5.0f} {self.mode:9s} "
            f"a=[{action}]{flown} band={self.band} margin={self.margin:.2f} {extra}" + (f" path={path}" if path else "")
        )


def trace_episode(
    env: Any, expert: FalterExpert, seed: int, path_vertices: int = 4, policy: Any = None
) -> tuple[list[TraceStep], dict[str, Any]]:
    """Fly one episode of ``env`` (a single falter_gym env) from ``reset(seed=seed)`` with ``expert``, as its
    ``predict`` does, or with ``policy`` (SB3's ``predict``, deterministic) while the expert plans alongside;
    returns every step's :class:`TraceStep` and the last ``info``."""
    obs, info = env.reset(seed=seed)
    memory = expert.new_memory(0)
    steps: list[TraceStep] = []
    done = False
    pstate, start = None, np.array([True])
    while not done:
        result = expert.plan(obs["depth"], obs["state"], memory)
        flown = None
        if policy is not None:
            act, pstate = policy.predict(obs, state=pstate, episode_start=start, deterministic=True)
            start = np.array([False])
            flown = np.asarray(act, np.float32).reshape(-1)
        obs, _, terminated, truncated, info = env.step(result.action if flown is None else flown)
        done = terminated or truncated
        path: tuple[tuple[float, float], ...] = ()
        offset = memory.world_offset()
        if result.path is not None and offset is not None:
            path = tuple((float(q[0] + offset[0]), float(q[1] + offset[1])) for q in result.path[:path_vertices])
        pos = np.asarray(info["position"], float)
        steps.append(
            TraceStep(
                len(steps),
                (float(pos[0]), float(pos[1]), float(pos[2])),
                math.degrees(float(info["yaw"])),
                result.mode,
                tuple(float(a) for a in result.action),
                memory.band,
                memory.margin,
                dict(result.extra),
                path,
                None if flown is None else tuple(float(a) for a in flown),
            )
        )
    return steps, info


#: An up command smaller than this [of 1] counts as none in :attr:`ModeDisagreement.up_agreement`.
UP_COMMAND_MIN = 0.1


@dataclass(frozen=True)
class ModeDisagreement:
    """The steps of shadowed episodes in one expert mode and how far the flown actions were from the
    expert's there: mean absolute difference per action dimension (forward, left, up, yaw; of [-1, 1]),
    and of the ``up_steps`` where the expert commanded up or down (by more than ``UP_COMMAND_MIN``), the
    share where the flown up command had the same sign (``up_agreement``; nan without such steps)."""

    mode: str
    steps: int
    share: float
    mean_abs: tuple[float, float, float, float]
    up_steps: int
    up_agreement: float

    def line(self) -> str:
        diffs = " ".join(f"{d:.2f}" for d in self.mean_abs)
        up = f"  up sign as the expert's in {self.up_agreement:.0%} of {self.up_steps}" if self.up_steps else ""
        return f"{self.mode:9s} {self.steps:6d} steps ({self.share:5.1%})  |flown - expert| = [{diffs}]{up}"


def disagreement(steps: list[TraceStep]) -> list[ModeDisagreement]:
    """Per expert mode, most steps first, over the steps that a policy flew (``flown`` set)."""
    shadowed = [s for s in steps if s.flown is not None]
    counts = Counter(s.mode for s in shadowed)
    out = []
    for m in sorted(counts, key=lambda m: (-counts[m], m)):
        expert = np.array([s.action for s in shadowed if s.mode == m], float)
        flown = np.array([s.flown for s in shadowed if s.mode == m], float)
        mean = np.abs(flown - expert).mean(axis=0)
        moving = np.abs(expert[:, 2]) > UP_COMMAND_MIN
        agree = (
            float(np.mean(np.sign(flown[moving, 2]) == np.sign(expert[moving, 2]))) if moving.any() else float("nan")
        )
        out.append(
            ModeDisagreement(
                m,
                len(expert),
                len(expert) / len(shadowed),
                (mean[0], mean[1], mean[2], mean[3]),
                int(moving.sum()),
                agree,
            )
        )
    return out


#: Steps before a contact over which :func:`contacts` averages the forward commands.
CONTACT_WINDOW = 8


@dataclass(frozen=True)
class ContactModes:
    """How a policy's collisions came about, seen by the shadowing expert: its mode at each contact step
    (most frequent first), and the forward command (of [-1, 1]) flown and the expert's, averaged over the
    last ``window`` steps of those episodes (``nan`` without a collision)."""

    collisions: int
    modes: tuple[tuple[str, int], ...]
    flown_forward: float
    expert_forward: float
    window: int = CONTACT_WINDOW

    def line(self) -> str:
        modes = ", ".join(f"{m} {n}" for m, n in self.modes) or "none"
        return (
            f"{self.collisions} collisions; the expert's mode at the contact: {modes}; forward command over the "
            f"last {self.window} steps: flown {self.flown_forward:+.2f}, the expert's {self.expert_forward:+.2f}"
        )


def contacts(episodes: list[tuple[list[TraceStep], bool]], window: int = CONTACT_WINDOW) -> ContactModes:
    """:class:`ContactModes` over shadowed episodes ``(steps, collided)``; the steps a policy flew only."""
    collided = [steps for steps, hit in episodes if hit and steps and steps[-1].flown is not None]
    counts = Counter(steps[-1].mode for steps in collided)
    last = [s for steps in collided for s in steps[-window:] if s.flown is not None]
    flown = float(np.mean([s.flown[0] for s in last])) if last else float("nan")  # type: ignore[index]
    expert = float(np.mean([s.action[0] for s in last])) if last else float("nan")
    modes = tuple(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))
    return ContactModes(len(collided), modes, flown, expert, window)


def nearest_primitives(prims: Primitives, position: np.ndarray, count: int = 3) -> list[tuple[float, str, int]]:
    """The ``count`` primitives of ``prims`` (:class:`falter_gym.envs.primitives.Primitives`) nearest to the
    point ``position`` [m]: (surface distance [m], kind, obstacle id; walls and floor have id -1)."""
    box_d, cyl_d = primitive_distances(np.asarray(position, float)[None], prims)
    rows = [(float(d), k.value, i) for d, k, i in zip(box_d[0], prims.box_kinds, prims.box_ids)]
    rows += [(float(d), k.value, i) for d, k, i in zip(cyl_d[0], prims.cylinder_kinds, prims.cylinder_ids)]
    return sorted(rows, key=lambda r: r[0])[:count]
