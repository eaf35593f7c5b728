"""The ``falter`` command line: ``falter demo``, ... (one console script with subcommands)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import falter_gym  # noqa: F401  (registers the environments)


def route_follower_action(state: np.ndarray) -> np.ndarray:
    """A depth-blind demo policy: yaw toward the route waypoint and fly at it (no obstacle avoidance).

    ``state`` is the env's state vector (see ``FalterEnv``); returns an action in [-1, 1]^4.
    """
    fwd, left, up = float(state[0]), float(state[1]), float(state[2])
    bearing = math.atan2(left, fwd)
    speed = max(0.0, math.cos(bearing)) * min(1.0, math.hypot(fwd, left) / 1.5)
    return np.clip(np.array([speed, 0.0, 0.5 * up, 1.5 * bearing], dtype=np.float32), -1.0, 1.0)


def cmd_demo(args: argparse.Namespace) -> int:
    env = gym.make(args.env, config=args.config)
    print(f"{args.env} ({args.config}): {args.episodes} episodes of the depth-blind route follower")
    print(
        f"{'seed':>8} {'steps':>5} {'success':>7} {'collision':>9} {'path [m]':>8} {'shortest [m]':>12} {'return':>8}"
    )
    rows = []
    for k in range(args.episodes):
        seed = args.seed + k
        obs, info = env.reset(seed=seed)
        total, steps, done = 0.0, 0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(route_follower_action(obs["state"]))
            total += float(reward)
            steps += 1
            done = terminated or truncated
        rows.append((info["is_success"], info["collision"], info["path_length"], info["shortest_path_length"], total))
        print(
            f"{seed:>8} {steps:>5} {info['is_success']!s:>7} {info['collision']!s:>9} {info['path_length']:>8.2f} "
            f"{info['shortest_path_length']:>12.2f} {total:>8.2f}"
        )
    arr = np.array(rows, dtype=float)
    print(
        f"mean: success {arr[:, 0].mean():.2f}, collision {arr[:, 1].mean():.2f}, path {arr[:, 2].mean():.2f} m, "
        f"return {arr[:, 4].mean():.2f}"
    )
    env.close()
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="falter", description="falter_gym: depth-camera quadrocopter navigation")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="a short rollout of a depth-blind route follower; prints episode metrics")
    demo.add_argument("--env", default="falter_gym/Rooms-v0", choices=sorted(falter_gym.ENV_IDS))
    demo.add_argument("--config", default="default", help="env preset (easy, default, hard) or YAML path")
    demo.add_argument("--episodes", type=int, default=3)
    demo.add_argument("--seed", type=int, default=1_000_000, help="first seed (held-out split starts at 10^6)")
    demo.set_defaults(func=cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
