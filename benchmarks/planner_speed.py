"""Planner speed: one FALTER expert frame (depth -> action), per preset and resolution, on one core.

"in flight": every frame the expert plans while it flies whole held-out Rooms-v0 episodes (seeds 10^6 +
0..N-1, each preset its own flights), its memory carried from frame to frame as in use; the env renders
and steps between frames (in one process: the simulation's memory traffic evicts the planner's map from
the cache). "alone": the same flights' frames re-planned in order from a fresh memory, nothing between
them, as a planner process on its own core would run them. "replay": frames recorded from the
default expert's flights, each re-planned from a fresh copy of the expert's memory at that frame, so
every preset times the same work (the copy's arrays are not in the cache, which the flights' are).
Printed beside the spiral search with a naive per-pixel rectangle check, measured in the same run, and
beside the same expert with the numpy references of its compiled loops (``baselines.kernels``) swapped in,
timed frame by frame alternately with the compiled one (a ratio that a busy host's slow phases, which shift
a single run's median by up to 30 %, hardly move).

    python benchmarks/planner_speed.py [--episodes 3] [--frames 300] [--core 0] [--repeats 1]
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import falter_gym  # noqa: F401
from falter_gym.baselines import FalterExpert, kernels
from falter_gym.baselines.expert import ExpertMemory
from falter_gym.planning import binary_depth, find_safe_area, naive_find_safe_area
from falter_gym.planning.safe_area import scaled_rect_wh


def record(width: int, height: int, n_frames: int) -> list[tuple[dict, ExpertMemory]]:
    """(observation, expert memory before it) pairs from expert-flown held-out episodes."""
    env = gym.make("falter_gym/Rooms-v0", sensor={"width": width, "height": height})
    expert = FalterExpert.from_env(env)
    out: list[tuple[dict, ExpertMemory]] = []
    seed = 1_000_000
    while len(out) < n_frames:
        obs, _ = env.reset(seed=seed)
        seed += 1
        memory, done = expert.new_memory(0), False  # with the known floor map, as predict() starts it
        while not done and len(out) < n_frames:
            out.append(({k: v.copy() for k, v in obs.items()}, copy.deepcopy(memory)))
            result = expert.plan(obs["depth"], obs["state"], memory)
            obs, _, terminated, truncated, _ = env.step(result.action)
            done = terminated or truncated
    env.close()
    return out


def time_flights(preset: str, width: int, height: int, episodes: int) -> list[float]:
    """Seconds per frame of the ``preset`` expert's ``plan`` over ``episodes`` whole held-out episodes that
    it flies itself (its known floor maps from its own env, as ``predict`` has them)."""
    env = gym.make("falter_gym/Rooms-v0", sensor={"width": width, "height": height})
    expert = FalterExpert.from_env(env, preset)
    times = []
    for seed in range(1_000_000, 1_000_000 + episodes):
        obs, _ = env.reset(seed=seed)
        memory, done = expert.new_memory(0), False
        while not done:
            t0 = time.perf_counter()
            result = expert.plan(obs["depth"], obs["state"], memory)
            times.append(time.perf_counter() - t0)
            obs, _, terminated, truncated, _ = env.step(result.action)
            done = terminated or truncated
    env.close()
    return times


def time_alone(preset: str, width: int, height: int, episodes: int) -> list[float]:
    """Seconds per frame of the ``preset`` expert re-planning the observations of its own flights (recorded
    first, the env stepping then), from a fresh memory and in order: the same frames and memory as in
    flight (the expert is deterministic; asserted on the actions), with nothing else between frames, as a
    planner on its own core would run."""
    env = gym.make("falter_gym/Rooms-v0", sensor={"width": width, "height": height})
    expert = FalterExpert.from_env(env, preset)
    times = []
    for seed in range(1_000_000, 1_000_000 + episodes):
        obs, _ = env.reset(seed=seed)
        memory, done, flown = expert.new_memory(0), False, []
        while not done:
            result = expert.plan(obs["depth"], obs["state"], memory)
            flown.append(({k: v.copy() for k, v in obs.items()}, result.action))
            obs, _, terminated, truncated, _ = env.step(result.action)
            done = terminated or truncated
        memory = expert.new_memory(0)  # (the episode's world, and so its known floor map, is still the env's)
        for frame, action in flown:
            t0 = time.perf_counter()
            result = expert.plan(frame["depth"], frame["state"], memory)
            times.append(time.perf_counter() - t0)
            assert np.array_equal(result.action, action), "the expert re-planned its flight differently"
    env.close()
    return times


def time_frames(expert: FalterExpert, frames: list[tuple[dict, ExpertMemory]], repeats: int = 1) -> list[float]:
    """Seconds per frame: the least of ``repeats`` timings of each frame (each from a fresh copy of its
    memory), so that a busy host's stalls do not count (repeats = 1: one timing)."""
    times = []
    for obs, memory in frames:
        best = float("inf")
        for _ in range(repeats):
            mem = copy.deepcopy(memory)
            t0 = time.perf_counter()
            expert.plan(obs["depth"], obs["state"], mem)
            best = min(best, time.perf_counter() - t0)
        times.append(best)
    return times


def compiled_vs_references(expert: FalterExpert, frames: list[tuple[dict, ExpertMemory]], repeats: int) -> float:
    """Median over frames of (time with the numpy references) / (time compiled), each the least of
    ``repeats`` timings, the two timed one after the other, frame by frame, in alternating order."""
    ratios = []
    for i, frame in enumerate(frames):
        compiled = reference = float("inf")
        for r in range(max(repeats, 1)):
            for use_reference in (True, False) if (i + r) % 2 else (False, True):
                with kernels.numpy_references() if use_reference else contextlib.nullcontext():
                    t = time_frames(expert, [frame])[0]
                if use_reference:
                    reference = min(reference, t)
                else:
                    compiled = min(compiled, t)
        ratios.append(reference / compiled)
    return statistics.median(ratios)


def summary(times: list[float]) -> str:
    q = np.percentile(np.array(times) * 1e3, [25, 50, 75, 95])
    return f"median {q[1]:7.3f} ms  IQR {q[0]:.3f}..{q[2]:.3f}  p95 {q[3]:.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3, help="held-out episodes flown per preset at 64x48")
    parser.add_argument("--frames", type=int, default=300, help="replayed frames at 64x48")
    parser.add_argument("--core", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1, help="time each frame this often, keep the least")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    budget_ms = 1000.0 / 15.0
    for width, height in ((64, 48), (640, 480)):
        n = args.frames if width == 64 else max(20, args.frames // 10)
        frames = record(width, height, n)
        env = gym.make("falter_gym/Rooms-v0", sensor={"width": width, "height": height})
        print(f"\n{width}x{height}; replay: {len(frames)} frames recorded from held-out Rooms-v0 episodes")
        episodes = args.episodes if width == 64 else max(1, args.episodes // 3)
        for preset in ("default", "thesis"):
            expert = FalterExpert.from_env(env, preset)
            times = time_flights(preset, width, height, episodes)
            med = statistics.median(times) * 1e3
            print(
                f"  expert[{preset:7s}] in flight {summary(times)}  ({budget_ms / med:5.1f}x inside the 66.7 ms "
                f"budget; {len(times)} frames, {episodes} episodes)"
            )
            times = time_alone(preset, width, height, episodes)
            med = statistics.median(times) * 1e3
            print(
                f"  expert[{preset:7s}] alone     {summary(times)}  ({budget_ms / med:5.1f}x inside the 66.7 ms budget)"
            )
            times = time_frames(expert, frames, args.repeats)
            med = statistics.median(times) * 1e3
            print(
                f"  expert[{preset:7s}] replay    {summary(times)}  ({budget_ms / med:5.1f}x inside the 66.7 ms budget)"
            )
            if preset == "default":
                ratio = compiled_vs_references(expert, frames, args.repeats)
                print(f"  expert[{preset:7s}] with the numpy references of its compiled loops: {ratio:.2f}x the time")
        rect = scaled_rect_wh((width, height))
        binaries = [binary_depth(falter_gym.depth_to_metres(o["depth"][0])) for o, _ in frames[: min(len(frames), 60)]]
        fast, naive = [], []
        for b in binaries:
            t0 = time.perf_counter()
            find_safe_area(b, rect)
            fast.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            naive_find_safe_area(b, rect)
            naive.append(time.perf_counter() - t0)
        ratio = statistics.median(naive) / statistics.median(fast)
        print(f"  spiral search, integral image  {summary(fast)}")
        print(f"  spiral search, per-pixel check {summary(naive)}  (naive / integral = {ratio:.1f}x)")
        env.close()


if __name__ == "__main__":
    main()
