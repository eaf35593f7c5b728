"""Soak test of the falter_gym environment (issue 6): many steps and resets, nothing may go wrong.

Runs ``Rooms-v0`` (and a share of ``Corridor-v0`` episodes in a second env) for ``--steps`` agent
steps and at least ``--min-resets`` resets, cycling three action patterns episode by episode:

* ``random``: i.i.d. uniform actions in [-1, 1];
* ``saturated``: every component at -1 or +1, re-drawn every 1-10 steps (full-speed dashes, full
  climbs and dives, full yaw);
* ``oscillating``: +-1 square or sine waves per component, periods of 2 to 40 steps, random phases.

Episodes end by termination, truncation, or an early ``reset()`` after a random 10-150 steps (so that
resets are frequent). Every 500th episode also sends a NaN action, which must raise ``ValueError`` and
leave the env usable. Checked on every step:

* no exception;
* the observation lies in the observation space, and it and the reward are finite;
* unless ``info["collision"]`` is set: the copter is inside the floor's extent and between floor and
  ceiling, its centre is in no primitive, and no primitive comes closer to its centre than half the
  copter's height (a primitive that close intersects the collision cylinder, so Bullet must have
  reported the contact);
* resident memory (``/proc/self/statm``) grows by less than ``--max-rss-growth`` after the warm-up
  (the first ``--warmup`` of the steps).

Prints the figures and exits non-zero if any check failed.

Usage::

    PYTHONPATH=. python benchmarks/soak.py [--steps 200000] [--min-resets 2000] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections import Counter
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

import falter_gym  # noqa: F401  (registers the ids)
from falter_gym.envs.proximity import ProximityFilter

PATTERNS = ("random", "saturated", "oscillating")


def rss_bytes() -> int:
    """Resident set size of this process [bytes]."""
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


class ActionPattern:
    """Actions of one episode for one of :data:`PATTERNS`."""

    def __init__(self, kind: str, rng: np.random.Generator) -> None:
        self.kind, self.rng = kind, rng
        self.hold = 0
        self.current = np.zeros(4, np.float32)
        self.period = rng.integers(2, 41, 4)
        self.phase = rng.uniform(0.0, 2.0 * math.pi, 4)
        self.square = rng.random(4) < 0.5

    def __call__(self, t: int) -> np.ndarray:
        rng = self.rng
        if self.kind == "random":
            return rng.uniform(-1.0, 1.0, 4).astype(np.float32)
        if self.kind == "saturated":
            if self.hold <= 0:
                self.current = rng.choice(np.array([-1.0, 1.0], np.float32), 4)
                self.hold = int(rng.integers(1, 11))
            self.hold -= 1
            return self.current.copy()
        wave = np.sin(2.0 * math.pi * t / self.period + self.phase)
        return np.where(self.square, np.sign(wave) + (wave == 0), wave).clip(-1.0, 1.0).astype(np.float32)


def make_probe(env: gym.Env) -> ProximityFilter:
    """Primitives closer to a point than the copter's half height (cannot be there without contact)."""
    base = env.unwrapped
    prims = base.world.primitives
    reach = base.vehicle.body_height / 2.0 - 0.01  # 1 cm of slack for rounding of the contact threshold
    return ProximityFilter(
        prims.boxes, prims.cylinders, np.full(prims.n_boxes, reach), np.full(prims.n_cylinders, reach)
    )


@dataclass
class SoakResult:
    steps: int = 0
    resets: int = 0
    episodes: Counter = field(default_factory=Counter)
    endings: Counter = field(default_factory=Counter)
    failures: list[str] = field(default_factory=list)
    nan_checks: int = 0
    wall_s: float = 0.0
    rss_warm: int = 0
    rss_end: int = 0
    rss_peak_after_warm: int = 0
    rss_samples: list[tuple[int, int]] = field(default_factory=list)

    @property
    def rss_growth(self) -> float:
        return (self.rss_end - self.rss_warm) / self.rss_warm if self.rss_warm else 0.0

    def fail(self, msg: str) -> None:
        if len(self.failures) < 50:
            self.failures.append(msg)
        elif len(self.failures) == 50:
            self.failures.append("... (more failures not recorded)")


def check_step(
    env: gym.Env, probe: ProximityFilter, obs: dict, reward: float, info: dict, where: str, res: SoakResult
) -> None:
    if not env.observation_space.contains(obs):
        res.fail(f"{where}: observation outside the observation space")
    for key, value in obs.items():
        if not np.all(np.isfinite(value)):
            res.fail(f"{where}: non-finite obs[{key!r}]")
    if not math.isfinite(reward):
        res.fail(f"{where}: non-finite reward {reward}")
    pos = info["position"]
    if not np.all(np.isfinite(pos)):
        res.fail(f"{where}: non-finite position {pos}")
        return
    if info["collision"]:
        return
    world = env.unwrapped.world
    if not world.contains(pos):
        res.fail(f"{where}: copter at {pos.tolist()} outside the floor/ceiling without collision=True")
    near = probe.candidates(pos)
    if len(near):
        res.fail(
            f"{where}: copter centre {pos.tolist()} within half its height of primitive(s) {near.tolist()} without collision=True"
        )


def run_soak(
    n_steps: int,
    min_resets: int,
    seed: int = 0,
    warmup: float = 0.1,
    corridor_share: float = 0.1,
    nan_every: int = 500,
    progress: bool = False,
) -> SoakResult:
    """Run the soak (see the module docstring); returns the figures and the failures."""
    rng = np.random.default_rng(seed)
    envs = {"rooms": gym.make("falter_gym/Rooms-v0"), "corridor": gym.make("falter_gym/Corridor-v0")}
    res = SoakResult()
    warm_step = int(warmup * n_steps)
    t0 = time.perf_counter()
    episode = 0
    try:
        while res.steps < n_steps or res.resets < min_resets:
            name = "corridor" if rng.random() < corridor_share else "rooms"
            env = envs[name]
            kind = PATTERNS[episode % len(PATTERNS)]
            ep_seed = seed * 1_000_003 + episode
            try:
                obs, info = env.reset(seed=ep_seed)
            except Exception as exc:  # noqa: BLE001 - the soak records every failure
                res.fail(f"reset(seed={ep_seed}) raised {type(exc).__name__}: {exc}")
                episode += 1
                continue
            res.resets += 1
            res.episodes[f"{name}/{kind}"] += 1
            probe = make_probe(env)
            check_step(env, probe, obs, 0.0, info, f"{name} seed {ep_seed} reset", res)
            if nan_every and episode % nan_every == nan_every - 1:
                res.nan_checks += 1
                try:
                    env.step(np.array([np.nan, 0.0, 0.0, 0.0], np.float32))
                    res.fail(f"{name} seed {ep_seed}: a NaN action did not raise")
                except ValueError:
                    pass
                except Exception as exc:  # noqa: BLE001
                    res.fail(f"{name} seed {ep_seed}: a NaN action raised {type(exc).__name__}, not ValueError")
            pattern = ActionPattern(kind, rng)
            limit = int(rng.integers(10, 151))
            ending = "early reset"
            for t in range(limit):
                where = f"{name} seed {ep_seed} step {t} ({kind})"
                try:
                    obs, reward, terminated, truncated, info = env.step(pattern(t))
                except Exception as exc:  # noqa: BLE001
                    res.fail(f"{where}: step raised {type(exc).__name__}: {exc}")
                    ending = "exception"
                    break
                res.steps += 1
                check_step(env, probe, obs, reward, info, where, res)
                if res.steps == warm_step:
                    res.rss_warm = rss_bytes()
                if res.steps % 5000 == 0:
                    rss = rss_bytes()
                    res.rss_samples.append((res.steps, rss))
                    if res.steps > warm_step:
                        res.rss_peak_after_warm = max(res.rss_peak_after_warm, rss)
                    if progress:
                        print(f"  {res.steps} steps, {res.resets} resets, RSS {rss / 2**20:.1f} MiB", flush=True)
                if terminated or truncated:
                    ending = "collision" if info["collision"] else "success" if info["is_success"] else "other end"
                    if truncated and not terminated:
                        ending = "truncated"
                    break
            res.endings[ending] += 1
            episode += 1
        res.rss_end = rss_bytes()  # before closing the envs, which frees their pybullet worlds
    finally:
        for env in envs.values():
            env.close()
    res.rss_warm = res.rss_warm or res.rss_end
    res.wall_s = time.perf_counter() - t0
    return res


def report(res: SoakResult, max_growth: float) -> bool:
    ok = not res.failures and res.rss_growth < max_growth
    mib = 2.0**20
    print(f"steps            {res.steps}  ({res.steps / res.wall_s:.0f} steps/s incl. checks, {res.wall_s:.1f} s)")
    print(f"resets           {res.resets}")
    print("episodes         " + ", ".join(f"{k} {v}" for k, v in sorted(res.episodes.items())))
    print("endings          " + ", ".join(f"{k} {v}" for k, v in sorted(res.endings.items())))
    print(f"NaN-action checks {res.nan_checks} (each must raise ValueError)")
    print(
        f"RSS              after warm-up {res.rss_warm / mib:.1f} MiB, end {res.rss_end / mib:.1f} MiB, "
        f"peak after warm-up {max(res.rss_peak_after_warm, res.rss_end) / mib:.1f} MiB, "
        f"growth {100 * res.rss_growth:+.2f} % (limit {100 * max_growth:.0f} %)"
    )
    if res.rss_samples:
        marks = res.rss_samples[:: max(1, len(res.rss_samples) // 8)]
        print("RSS trace        " + ", ".join(f"{s // 1000}k: {r / mib:.1f}" for s, r in marks))
    print(f"failures         {len(res.failures)}")
    for msg in res.failures[:20]:
        print(f"  FAIL {msg}")
    print("soak: " + ("PASS" if ok else "FAIL"))
    return ok


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--min-resets", type=int, default=2_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--warmup", type=float, default=0.1, help="share of the steps before the RSS baseline")
    parser.add_argument("--max-rss-growth", type=float, default=0.05, help="allowed RSS growth after warm-up")
    parser.add_argument("--core", type=int, default=None, help="pin to this core")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args()
    if args.core is not None:
        os.sched_setaffinity(0, {args.core})
    res = run_soak(args.steps, args.min_resets, args.seed, args.warmup, progress=not args.quiet)
    sys.exit(0 if report(res, args.max_rss_growth) else 1)


if __name__ == "__main__":
    main()
