"""The ``falter`` command line: ``falter demo``, ... (one console script with subcommands)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import falter_gym  # noqa: F401  (registers the environments)
from falter_gym.agents import cli as agents_cli
from falter_gym.agents.config import SPLIT_FIRST_SEED as SPLIT_SEEDS
from falter_gym.figures import cli as figures_cli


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


def cmd_expert(args: argparse.Namespace) -> int:
    """The expert through the agents' evaluation code path (the one ``falter evaluate`` uses)."""
    from falter_gym.agents.config import EnvSpec
    from falter_gym.agents.evaluation import evaluate, record_video, split_seeds

    spec = EnvSpec(id=args.env, config=args.config)
    seeds = split_seeds(args.split, args.episodes, args.offset)
    policy = f"expert:{args.preset}"
    print(
        f"FALTER expert ({args.preset}) on {args.env} ({args.config}), {args.episodes} {args.split} episodes "
        f"from seed {seeds[0]}"
    )
    print(f"{'seed':>8} {'success':>7} {'collision':>9} {'timeout':>7} {'path [m]':>8} {'shortest [m]':>12} {'SPL':>5}")
    results = evaluate(policy, spec, seeds, workers=args.workers)
    for r in results:
        print(
            f"{r.seed:>8} {r.success!s:>7} {r.collision!s:>9} {r.timeout!s:>7} {r.path_length:>8.2f} "
            f"{r.shortest_path_length:>12.2f} {r.spl:>5.2f}"
        )
    a = np.array(
        [
            (r.success, r.collision, r.timeout, r.path_length / r.shortest_path_length, r.spl,
             r.start_distance - r.final_distance, 1.0 - r.final_distance / max(r.start_distance, 1e-9))
            for r in results
        ],
        dtype=float,
    )  # fmt: skip
    print(
        f"mean over {len(a)}: success {a[:, 0].mean():.3f}, collision {a[:, 1].mean():.3f}, "
        f"timeout {a[:, 2].mean():.3f}, path/shortest {a[:, 3].mean():.2f}, SPL {a[:, 4].mean():.3f}, "
        f"route progress {a[:, 5].mean():.2f} m ({100 * a[:, 6].mean():.0f} % of the route flown before the end"
        f" or the first collision)"
    )
    if args.video:
        record_video(policy, spec, seeds[0], args.video)
        print(f"video of episode {seeds[0]}: {args.video}")
    return 0


def cmd_trace(args: argparse.Namespace) -> int:
    """Episodes of the expert, step by step: its decisions, and what it ended next to; with --policy
    the policy flies and the expert shadows it (the disagreement by mode over all the episodes, and the
    expert's mode at each collision's contact)."""
    from falter_gym.agents.policies import load_policy
    from falter_gym.baselines import FalterExpert
    from falter_gym.baselines.trace import TraceStep, contacts, disagreement, nearest_primitives, trace_episode

    if args.episodes < 1:
        raise SystemExit(f"falter trace: --episodes {args.episodes}: allowed values: 1 or more")
    env = gym.make(args.env, config=args.config)
    policy = load_policy(args.policy, env) if args.policy is not None else None
    expert = FalterExpert.from_env(env, args.preset)
    episodes: list[tuple[list[TraceStep], bool]] = []
    for seed in range(args.seed, args.seed + args.episodes):
        steps, info = trace_episode(env, expert, seed, policy=policy)
        episodes.append((steps, bool(info["collision"])))
        if args.episodes > 1:
            print(f"episode {seed}")
        for s in steps:
            if s.step % args.every == 0 or s.step == len(steps) - 1:
                print(s.line())
        end = "success" if info["is_success"] else "collision" if info["collision"] else "timeout"
        print(f"end: {end} after {len(steps)} steps at {np.round(np.asarray(info['position']), 2).tolist()}")
        for dist, kind, ident in nearest_primitives(env.unwrapped.world.primitives, np.asarray(info["position"])):
            print(f"  {dist:.3f} m from a {kind} (obstacle {ident})")
    if policy is not None:
        traced = [s for steps, _ in episodes for s in steps]
        over = f" over {args.episodes} episodes ({len(traced)} steps)" if args.episodes > 1 else ""
        print(f"{args.policy} flew; the expert's mode and its distance from the expert's action there{over}:")
        for row in disagreement(traced):
            print("  " + row.line())
        print("  " + contacts(episodes).line())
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
    ex = sub.add_parser("expert", help="run the FALTER expert on held-out episodes; per-episode and mean metrics")
    ex.add_argument("--env", default="falter_gym/Rooms-v0", choices=sorted(falter_gym.ENV_IDS))
    ex.add_argument("--config", default="default", help="env preset or YAML path")
    ex.add_argument("--preset", default="default", help="expert preset (configs/expert: default, thesis) or YAML")
    ex.add_argument("--episodes", type=int, default=10)
    ex.add_argument("--split", default="test", choices=sorted(SPLIT_SEEDS), help="train: seeds from 0, test: 10^6")
    ex.add_argument("--offset", type=int, default=0, help="skip this many seeds of the split")
    ex.add_argument("--video", default=None, help="save the first episode as this .mp4 (chase view + map inset)")
    ex.add_argument("--workers", type=int, default=1, help="evaluation processes")
    ex.set_defaults(func=cmd_expert)
    tr = sub.add_parser("trace", help="episodes of the FALTER expert step by step (mode, band, path; what it hit)")
    tr.add_argument(
        "seed", type=int, help="the (first) episode's seed (held-out split from 10^6, validation from 1.5*10^6)"
    )
    tr.add_argument("--env", default="falter_gym/Rooms-v0", choices=sorted(falter_gym.ENV_IDS))
    tr.add_argument("--config", default="default", help="env preset or YAML path")
    tr.add_argument("--preset", default="default", help="expert preset (configs/expert: default, thesis) or YAML")
    tr.add_argument("--every", type=int, default=1, help="print every N-th step (and the last)")
    tr.add_argument("--episodes", type=int, default=1, help="episodes of seeds SEED, SEED+1, ...")
    tr.add_argument(
        "--policy",
        default=None,
        help="a policy (PATH.zip, random, ensemble:A.zip,B.zip) flies the episode; the expert plans alongside",
    )
    tr.set_defaults(func=cmd_trace)
    agents_cli.add_parsers(sub)
    figures_cli.add_parser(sub)
    from falter_gym.perception.bench import add_parser as add_perception_bench

    add_perception_bench(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
