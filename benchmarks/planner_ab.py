"""Planner speed against an earlier revision: both experts plan every frame of the same flights, in one process.

The expert of git revision ``--base`` (its ``falter_gym`` and ``configs`` exported to a temporary folder
and imported as the package ``falter_gym_base``) and the working tree's expert fly whole held-out
``Rooms-v0`` episodes (seeds 10^6 + 0..N-1) together: every frame both plan the same observation, each
with its own memory, in alternating order, and the env steps with the working tree's action after
asserting that the base's is the same, bit for bit (a change that alters the flight stops the run at the
first differing frame). The host's slow phases, which move a single run's median by up to 50 % on a
shared VM, slow both alike; the printed ratios are measured within the one run. Both experts' memories
share the caches here, so the absolute times lie above ``planner_speed.py``'s.

    python benchmarks/planner_ab.py --base 65ead50 [--episodes 5] [--size 64x48] [--core 0]
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import falter_gym  # noqa: F401  (registers the envs)
from falter_gym.baselines import FalterExpert

BASE_PACKAGE = "falter_gym_base"
_IMPORT = re.compile(r"\bfalter_gym(?=[.:\s]|$)", re.MULTILINE)


def export_base(revision: str, root: Path) -> None:
    """``falter_gym/`` and ``configs/`` of ``revision`` under ``root``, the package renamed to
    ``falter_gym_base`` in its own imports (``configs/`` beside it, where the package looks for them)."""
    repo = Path(__file__).resolve().parent.parent
    archive = subprocess.run(
        ["git", "-C", str(repo), "archive", "--format=tar", revision, "falter_gym", "configs"],
        check=True,
        capture_output=True,
    ).stdout
    tar_path = root / "base.tar"
    tar_path.write_bytes(archive)
    with tarfile.open(tar_path) as tar:
        tar.extractall(root, filter="data")
    (root / "falter_gym").rename(root / BASE_PACKAGE)
    for source in (root / BASE_PACKAGE).rglob("*.py"):
        text = source.read_text()
        source.write_text(_IMPORT.sub(BASE_PACKAGE, text))


def paired_flights(base: object, new: FalterExpert, env: gym.Env, episodes: int) -> tuple[list[float], list[float]]:
    """Seconds per frame of ``base.plan`` and ``new.plan`` on the same frames (see the module docstring)."""
    t_base: list[float] = []
    t_new: list[float] = []
    for seed in range(1_000_000, 1_000_000 + episodes):
        obs, _ = env.reset(seed=seed)
        m_base, m_new = base.new_memory(0), new.new_memory(0)  # type: ignore[attr-defined]
        done, frame = False, 0
        while not done:
            for which in (0, 1) if frame % 2 else (1, 0):
                t0 = time.perf_counter()
                if which:
                    r_base = base.plan(obs["depth"], obs["state"], m_base)  # type: ignore[attr-defined]
                    t_base.append(time.perf_counter() - t0)
                else:
                    r_new = new.plan(obs["depth"], obs["state"], m_new)
                    t_new.append(time.perf_counter() - t0)
            if not np.array_equal(r_base.action, r_new.action):
                raise SystemExit(
                    f"the experts' actions differ at seed {seed}, frame {frame}: {r_base.action} vs {r_new.action}"
                )
            obs, _, terminated, truncated, _ = env.step(r_new.action)
            done, frame = terminated or truncated, frame + 1
    return t_base, t_new


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="git revision of the baseline expert")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--size", default="64x48", help="camera WIDTHxHEIGHT")
    parser.add_argument("--preset", default="default")
    parser.add_argument("--core", type=int, default=0)
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    with tempfile.TemporaryDirectory() as tmp:
        export_base(args.base, Path(tmp))
        # The working tree's env, made before the base package registers its own under the same ids.
        env = gym.make("falter_gym/Rooms-v0", sensor={"width": width, "height": height})
        sys.path.insert(0, tmp)
        base_module = importlib.import_module(f"{BASE_PACKAGE}.baselines")
        base = base_module.FalterExpert.from_env(env, args.preset)
        new = FalterExpert.from_env(env, args.preset)
        t_base, t_new = paired_flights(base, new, env, args.episodes)
        env.close()
    per_frame = np.array(t_base) / np.array(t_new)
    med_base, med_new = statistics.median(t_base) * 1e3, statistics.median(t_new) * 1e3
    q = np.percentile(per_frame, [25, 75])
    print(
        f"expert[{args.preset}] at {width}x{height}, {len(t_new)} frames of {args.episodes} held-out episodes, same actions"
    )
    print(f"  base {args.base}: median {med_base:.3f} ms   working tree: median {med_new:.3f} ms")
    print(
        f"  base / working tree: {med_base / med_new:.3f}x (medians), per frame median {np.median(per_frame):.3f}x (IQR {q[0]:.3f}..{q[1]:.3f})"
    )


if __name__ == "__main__":
    main()
