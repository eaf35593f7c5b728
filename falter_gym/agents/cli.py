"""Subcommands ``falter train | imitate | select | average | evaluate | compare`` (registered by :mod:`falter_gym.cli`)."""

from __future__ import annotations

import argparse
import json

import falter_gym
from falter_gym.agents.config import SPLITS, CompareConfig, EnvSpec, ImitateConfig, TrainConfig, load_run_config

_OVERRIDES_HELP = "config overrides as dotted key=value, e.g. total_timesteps=5000 ppo.n_steps=256"


def cmd_train(args: argparse.Namespace) -> int:
    from falter_gym.agents.train import train

    cfg = load_run_config(TrainConfig, args.config, "agents", args.overrides)
    path = train(cfg, resume=args.resume)
    summary = json.loads(path.with_name("train_summary.json").read_text())
    print(f"model: {path} ({summary['timesteps']} steps, {summary['wall_time_s'] / 60:.1f} min wall)")
    return 0


def cmd_imitate(args: argparse.Namespace) -> int:
    from falter_gym.agents.imitate import imitate

    cfg = load_run_config(ImitateConfig, args.config, "agents", args.overrides)
    path = imitate(cfg, workers=args.workers)
    for r in json.loads(path.with_name("imitation_log.json").read_text()):
        print(f"round {r['round']}: beta {r['beta']:.2f}, {r['samples']} samples, held-out action MSE {r['val_error']}")
    print(f"model: {path}")
    return 0


def cmd_select(args: argparse.Namespace) -> int:
    from falter_gym.agents.selection import VALIDATION_FILE, select_run

    path = select_run(args.run, args.episodes, args.name, workers=args.workers)
    result = json.loads(path.with_name(VALIDATION_FILE).read_text())
    print(f"{args.run}: its kept models on {args.episodes} held-out episodes from seed {result['seeds'][0]}")
    print(f"{'model':>5} {'success':>7} {'collision':>9} {'timeout':>7} {'SPL':>5}")
    for m, s in result["models"].items():
        print(f"{m:>5} {s['success']:>7.2f} {s['collision']:>9.2f} {s['timeout']:>7.2f} {s['spl']:>5.2f}")
    print(f"selected: model {result['selected']} ({result['wall_time_s'] / 60:.1f} min); model: {path}")
    return 0


def cmd_average(args: argparse.Namespace) -> int:
    from pathlib import Path

    from falter_gym.agents.compare import pooled_training
    from falter_gym.agents.selection import average_weights
    from falter_gym.config import atomic_write_text

    models = [Path(m) for m in args.models]
    out = average_weights(models, Path(args.out))
    print(f"the mean weights of {len(models)} models (normaliser of {models[-1]}): {out}")
    summary, info = out.parent / "train_summary.json", pooled_training(models, "average")
    if info is not None and not summary.exists():  # (in a run folder of its own, the run's summary counts)
        info["averaged"] = [str(m) for m in models]
        atomic_write_text(summary, json.dumps(info, indent=2))
        print(f"training of its runs: {info['wall_time_s'] / 60:.1f} min ({summary})")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from falter_gym.agents.evaluation import evaluate, record_video, split_seeds
    from falter_gym.agents.metrics import METRICS, json_safe, summarise
    from falter_gym.config import atomic_write_text

    spec = EnvSpec(id=args.env, config=args.config)
    seeds = split_seeds(args.split, args.episodes, args.offset)
    results = evaluate(args.policy, spec, seeds, workers=args.workers, policy_seed=args.seed)
    print(f"{args.policy} on {args.env} ({args.config}), {len(seeds)} {args.split} episodes from seed {seeds[0]}")
    print(f"{'seed':>8} {'success':>7} {'collision':>9} {'timeout':>7} {'path [m]':>8} {'SPL':>5} {'clear [m]':>9}")
    for r in results:
        print(
            f"{r.seed:>8} {r.success!s:>7} {r.collision!s:>9} {r.timeout!s:>7} {r.path_length:>8.2f} "
            f"{r.spl:>5.2f} {r.min_clearance:>9.2f}"
        )
    summary = summarise(results)
    for m, unit in METRICS.items():
        s = summary[m]
        print(f"{m:>14}: {s['mean']:.3f} [{s['ci_low']:.3f}, {s['ci_high']:.3f}] {unit}")
    if args.out:
        report = {
            "policy": args.policy,
            "env": {"id": args.env, "config": args.config},
            "split": args.split,
            "seeds": seeds,
            "summary": summary,
            "episodes": [r.to_json(trajectory=False) for r in results],
        }
        atomic_write_text(args.out, json.dumps(json_safe(report), indent=1))
        print(f"episodes and summary: {args.out}")
    if args.video:
        record_video(args.policy, spec, seeds[0], args.video, args.seed)
        print(f"video of episode {seeds[0]}: {args.video}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from falter_gym.agents.compare import compare

    cfg = load_run_config(CompareConfig, args.config, "compare", args.overrides)
    out = compare(cfg)
    print((out / "results.md").read_text())
    print(f"report: {out}/ (results.json, results.md, bars.png, trajectories.png, videos/)")
    return 0


def add_parsers(sub: argparse._SubParsersAction) -> None:
    tr = sub.add_parser("train", help="train an SB3 agent (PPO, SAC, TD3) from a config of configs/agents")
    tr.add_argument("config", help="preset of configs/agents (ppo, sac, td3, ppo_finetune) or YAML path")
    tr.add_argument("overrides", nargs="*", help=_OVERRIDES_HELP)
    tr.add_argument("--resume", action="store_true", help="continue the run folder's latest checkpoint")
    tr.set_defaults(func=cmd_train)

    im = sub.add_parser("imitate", help="behaviour cloning or DAgger from the FALTER expert")
    im.add_argument("config", help="preset of configs/agents (bc, dagger) or YAML path")
    im.add_argument("overrides", nargs="*", help=_OVERRIDES_HELP)
    im.add_argument("--workers", type=int, default=1, help="processes collecting expert-labelled episodes")
    im.set_defaults(func=cmd_imitate)

    se = sub.add_parser(
        "select", help="choose a finished DAgger run's model by its kept rounds' episodes on held-out worlds"
    )
    se.add_argument("run", help="run folder of a DAgger run that kept its rounds (select_rollouts or select_episodes)")
    se.add_argument("--episodes", type=int, default=100, help="held-out episodes per kept model (select_episodes)")
    se.add_argument("--name", required=True, help="the new run folder, beside the run, that holds the pick")
    se.add_argument("--workers", type=int, default=1, help="evaluation processes")
    se.set_defaults(func=cmd_select)

    av = sub.add_parser("average", help="the mean policy weights (SWA) of models of one architecture, as a model")
    av.add_argument(
        "models",
        nargs="+",
        help="SB3 .zip models, such as a run's rounds/round<m>.zip; the last one's normaliser is kept",
    )
    av.add_argument("--out", required=True, help="the averaged model's .zip path")
    av.set_defaults(func=cmd_average)

    ev = sub.add_parser("evaluate", help="evaluate one policy on held-out episodes (the code path of compare)")
    ev.add_argument(
        "--policy",
        required=True,
        help="expert, expert:<preset>, random, PATH.zip, or ensemble:A.zip,B.zip (mean action)",
    )
    ev.add_argument("--env", default="falter_gym/Rooms-v0", choices=sorted(falter_gym.ENV_IDS))
    ev.add_argument("--config", default="default", help="env preset or YAML path")
    ev.add_argument("--split", default="test", choices=SPLITS)
    ev.add_argument("--episodes", type=int, default=10)
    ev.add_argument("--offset", type=int, default=0, help="skip this many seeds of the split")
    ev.add_argument("--workers", type=int, default=1, help="evaluation processes")
    ev.add_argument("--seed", type=int, default=0, help="seed of the random policy")
    ev.add_argument("--video", default=None, help="also save the first episode as this .mp4")
    ev.add_argument(
        "--out",
        default=None,
        help="also write the episodes and summary as JSON here (train's replay.episodes reads it)",
    )
    ev.set_defaults(func=cmd_evaluate)

    co = sub.add_parser("compare", help="evaluate several policies on the same episodes; table, plots, videos")
    co.add_argument("config", help="preset of configs/compare (quick, full) or YAML path")
    co.add_argument("overrides", nargs="*", help=_OVERRIDES_HELP)
    co.set_defaults(func=cmd_compare)
