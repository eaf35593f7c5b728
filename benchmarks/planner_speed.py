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
    python benchmarks/planner_speed.py --stages [--episodes 5]   # where the default frame's time goes
    python benchmarks/planner_speed.py --presets default OTHER.yaml   # presets side by side (first: vs numpy)
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import functools
import os
import statistics
import time
from collections.abc import Iterator
from pathlib import Path

import gymnasium as gym
import numpy as np

import falter_gym  # noqa: F401
import falter_gym.baselines.expert as expert_module
from falter_gym.baselines import FalterExpert, kernels
from falter_gym.baselines.expert import ExpertMemory, _FrameCache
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


#: Stages of the mapping planner's frame timed by ``--stages``: (owner, attribute, indent), each nested in
#: the stage above it with a smaller indent (``window``: every band window of the frame, wherever read).
STAGES = (
    (FalterExpert, "plan", 0),
    (FalterExpert, "_update_memory", 1),
    (expert_module, "binary_depth", 2),
    (expert_module, "remove_small_blobs", 2),
    (FalterExpert, "_map_points", 2),
    (expert_module, "map_frame_points", 3),
    (expert_module, "rays_meet_known", 3),
    (FalterExpert, "_mark_seen", 2),
    (expert_module, "mark_band_rays", 3),
    (FalterExpert, "_other_bands_clear", 1),
    (FalterExpert, "_band_path", 1),
    (FalterExpert, "_band_view", 2),
    (_FrameCache, "inflated", 2),
    (FalterExpert, "_band_path_from", 2),
    (FalterExpert, "path_clearance", 1),
    (_FrameCache, "window", 1),
)


@contextlib.contextmanager
def stage_timers(totals: dict[str, float]) -> Iterator[None]:
    """Within this context each of :data:`STAGES` adds its seconds to ``totals[name]`` (a timer around
    every call: about a microsecond each, so the stages' sum exceeds a plain frame's time a little)."""
    saved = []
    for owner, name, _ in STAGES:
        original = owner.__dict__[name] if isinstance(owner, type) else getattr(owner, name)
        function = original.__func__ if isinstance(original, staticmethod) else original

        def timed(*args: object, _f: object = function, _name: str = name, **kwargs: object) -> object:
            t0 = time.perf_counter()
            try:
                return _f(*args, **kwargs)  # type: ignore[operator]
            finally:
                totals[_name] = totals.get(_name, 0.0) + time.perf_counter() - t0

        functools.update_wrapper(timed, function)
        setattr(owner, name, staticmethod(timed) if isinstance(original, staticmethod) else timed)
        saved.append((owner, name, original))
    try:
        yield
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)


def print_stages(width: int, height: int, episodes: int) -> None:
    """Milliseconds per frame and share of the frame of each of :data:`STAGES`, in flight (the default preset)."""
    totals: dict[str, float] = {}
    with stage_timers(totals):
        frames = len(time_flights("default", width, height, episodes)[0])
    whole = totals["plan"]
    print(f"expert[default] at {width}x{height} in flight, {frames} frames of {episodes} episodes: ms per frame, share")
    for _, name, indent in STAGES:
        ms = totals.get(name, 0.0) / frames * 1e3
        print(f"  {'  ' * indent}{name:{24 - 2 * indent}s} {ms:7.3f}  {100 * totals.get(name, 0.0) / whole:5.1f} %")


def time_flights(
    preset: str, width: int, height: int, episodes: int, alone: bool = False
) -> tuple[list[float], list[float]]:
    """Seconds per frame of the ``preset`` expert's ``plan`` over ``episodes`` whole held-out episodes that
    it flies itself (its known floor maps from its own env, as ``predict`` has them), and with ``alone``
    also of the same frames re-planned after each episode, in order from a fresh memory with nothing
    between them: the same frames and memory as in flight (the expert is deterministic; asserted on the
    actions), as a planner on its own core would run them (else an empty list)."""
    env = gym.make("falter_gym/Rooms-v0", sensor={"width": width, "height": height})
    expert = FalterExpert.from_env(env, preset)
    in_flight: list[float] = []
    replanned: list[float] = []
    for seed in range(1_000_000, 1_000_000 + episodes):
        obs, _ = env.reset(seed=seed)
        memory, done, flown = expert.new_memory(0), False, []
        while not done:
            t0 = time.perf_counter()
            result = expert.plan(obs["depth"], obs["state"], memory)
            in_flight.append(time.perf_counter() - t0)
            if alone:
                flown.append(({k: v.copy() for k, v in obs.items()}, result.action))
            obs, _, terminated, truncated, _ = env.step(result.action)
            done = terminated or truncated
        memory = expert.new_memory(0)  # (the episode's world, and so its known floor map, is still the env's)
        for frame, action in flown:
            t0 = time.perf_counter()
            result = expert.plan(frame["depth"], frame["state"], memory)
            replanned.append(time.perf_counter() - t0)
            assert np.array_equal(result.action, action), "the expert re-planned its flight differently"
    env.close()
    return in_flight, replanned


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
    parser.add_argument("--stages", action="store_true", help="only the default frame's stages, in flight at 64x48")
    parser.add_argument(
        "--presets",
        nargs="+",
        default=["default", "thesis"],
        help="expert presets timed, names (configs/expert) or YAML paths (the first also against its numpy references)",
    )
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    if args.stages:
        print_stages(64, 48, args.episodes)
        return
    budget_ms = 1000.0 / 15.0
    for width, height in ((64, 48), (640, 480)):
        n = args.frames if width == 64 else max(20, args.frames // 10)
        frames = record(width, height, n)
        env = gym.make("falter_gym/Rooms-v0", sensor={"width": width, "height": height})
        print(f"\n{width}x{height}; replay: {len(frames)} frames recorded from held-out Rooms-v0 episodes")
        episodes = args.episodes if width == 64 else max(1, args.episodes // 3)
        for preset in args.presets:
            expert = FalterExpert.from_env(env, preset)
            in_flight, alone = time_flights(preset, width, height, episodes, alone=True)
            replay = time_frames(expert, frames, args.repeats)
            name = Path(preset).stem if preset.endswith((".yaml", ".yml")) else preset
            for label, times, extra in (
                ("in flight", in_flight, f"; {len(in_flight)} frames, {episodes} episodes"),
                ("alone    ", alone, ""),
                ("replay   ", replay, ""),
            ):
                med = statistics.median(times) * 1e3
                print(
                    f"  expert[{name:7s}] {label} {summary(times)}  ({budget_ms / med:5.1f}x inside the 66.7 ms budget{extra})"
                )
            if preset == args.presets[0]:
                ratio = compiled_vs_references(expert, frames, args.repeats)
                print(f"  expert[{name:7s}] with the numpy references of its compiled loops: {ratio:.2f}x the time")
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
