"""``falter compare``: several policies on the *same* held-out episodes; writes ``results.json``, a
Markdown table (``results.md``), plots (``bars.png``, ``trajectories.png``, ``learning_curves.png``) and
one video per policy, into ``<out_dir>/<name>/``."""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import EngFormatter  # noqa: E402

from falter_gym.agents.config import CompareConfig  # noqa: E402
from falter_gym.agents.envs import make_env  # noqa: E402
from falter_gym.agents.evaluation import evaluate, record_video, split_seeds  # noqa: E402
from falter_gym.agents.metrics import (  # noqa: E402
    METRICS,
    EpisodeResult,
    iqm_ci,
    json_safe,
    paired_successes,
    summarise,
)
from falter_gym.agents.policies import ENSEMBLE_PREFIX, ensemble_paths  # noqa: E402
from falter_gym.config import atomic_write_text, to_dict  # noqa: E402
from falter_gym.envs.primitives import Kind  # noqa: E402
from falter_gym.envs.world import rasterize  # noqa: E402

#: Metric columns of the Markdown table, in order (each cell: mean [95 % CI]).
TABLE_COLUMNS = (
    "success",
    "collision",
    "timeout",
    "spl",
    "soft_spl",
    "path_length",
    "time_to_goal",
    "mean_speed",
    "min_clearance",
)
_PLOT_METRICS = ("success", "spl", "collision")


def _run_folder(model: Path) -> Path | None:
    """The folder holding the ``train_summary.json`` of a model: its own, or for a checkpoint or a kept
    DAgger round (``<run>/checkpoints/x.zip``, ``<run>/rounds/x.zip``) its run's."""
    for folder in (model.parent, model.parent.parent):
        if (folder / "train_summary.json").is_file():
            return folder
    return None


def pooled_training(models: list[Path], algo: str) -> dict[str, Any] | None:
    """The training of a policy made of ``models`` (an ensemble's members, the models whose weights an
    average took): the sum over their distinct run folders' ``train_summary.json`` (wall time including the
    imitation each started from; members from one run, such as its rounds or checkpoints, count that run
    once and whole), or None when a model has no run folder."""
    folders = [_run_folder(model) for model in models]
    if any(f is None for f in folders):
        return None
    runs = list(dict.fromkeys(folders))
    members = [json.loads((f / "train_summary.json").read_text()) for f in runs]
    return {
        "algo": algo,
        "timesteps": sum(int(m.get("timesteps", 0)) for m in members),
        "wall_time_s": sum(m.get("wall_time_s", 0.0) + m.get("init_wall_time_s", 0.0) for m in members),
        "note": f"the sum of its {len(models)} members' training ({len(runs)} distinct {'run' if len(runs) == 1 else 'runs'})",
        "runs": [str(f) for f in runs],
    }


def training_info(policy: str) -> dict[str, Any] | None:
    """The ``train_summary.json`` of a model's run folder (training wall time, timesteps), if any; for a
    checkpoint, the whole run's (an upper bound on the time to reach it); for an ensemble, the sum over
    its members' distinct runs (members from one run, such as its rounds, count that run once)."""
    if policy.startswith(ENSEMBLE_PREFIX):
        return pooled_training([Path(path) for path in ensemble_paths(policy)], "ensemble")
    if not policy.endswith(".zip"):
        return None
    model = Path(policy)
    folder = _run_folder(model)
    if folder is None:
        return None
    info = json.loads((folder / "train_summary.json").read_text())
    if folder != model.parent:
        info["note"] = "the whole run's time (this is one of its checkpoints or kept rounds)"
    return info


def _fmt(stat: dict[str, float]) -> str:
    m, lo, hi = stat["mean"], stat["ci_low"], stat["ci_high"]
    if m is None or (isinstance(m, float) and math.isnan(m)):
        return "–"
    if lo is None or math.isnan(lo):
        return f"{m:.2f}"
    return f"{m:.2f} [{lo:.2f}, {hi:.2f}]"


def paired_table(models: dict[str, list[list[EpisodeResult]]]) -> list[dict[str, Any]]:
    """Paired successes (:func:`~falter_gym.agents.metrics.paired_successes`) of every two policies, for
    each training seed both have: ``seed`` is the position in ``[policy, *other_seeds]`` (0: the row's own
    model; the expert and random have position 0 only)."""
    names = list(models)
    rows = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            for k in range(min(len(models[a]), len(models[b]))):
                counts = paired_successes([r.success for r in models[a][k]], [r.success for r in models[b][k]])
                rows.append({"a": a, "b": b, "seed": k, **counts})
    return rows


def markdown_table(report: dict[str, Any]) -> str:
    """The comparison table: every metric's mean [95 % CI] per policy, and its training wall time."""
    header = ["policy", *TABLE_COLUMNS, "train wall [min]"]
    units = {m: f" [{u}]" if u else "" for m, u in METRICS.items()}
    lines = [
        "| " + " | ".join([header[0]] + [m + units[m] for m in TABLE_COLUMNS] + [header[-1]]) + " |",
        "|" + "---|" * len(header),
    ]
    for name, entry in report["policies"].items():
        s = entry["summary"]
        train = entry.get("training")
        wall = "–"
        if train:
            wall = f"{(train.get('wall_time_s', 0.0) + train.get('init_wall_time_s', 0.0)) / 60:.1f}"
        lines.append("| " + " | ".join([name] + [_fmt(s[m]) for m in TABLE_COLUMNS] + [wall]) + " |")
    seeded = {n: e["over_training_seeds"] for n, e in report["policies"].items() if "over_training_seeds" in e}
    if seeded:
        lines += [
            "",
            "| policy | training seeds | IQM success | IQM SPL | IQM collision | success per seed |",
            "|---|---|---|---|---|---|",
        ]
        for name, q in seeded.items():
            cells = [
                f"{q[m]['iqm']:.2f} [{q[m]['ci_low']:.2f}, {q[m]['ci_high']:.2f}]"
                for m in ("success", "spl", "collision")
            ]
            per_seed = ", ".join(f"{x:.2f}" for x in q["success"]["per_seed"])
            lines.append(f"| {name} | {q['runs']} | " + " | ".join(cells) + f" | {per_seed} |")
    paired = report.get("paired", []) if seeded else []  # (single-seed reports stay as they were)
    if paired:
        lines += [
            "",
            "| policy a | policy b | training seed | both succeed | only a | only b | neither |",
            "|---|---|---|---|---|---|---|",
        ]
        for p in paired:
            lines.append(
                f"| {p['a']} | {p['b']} | {p['seed'] + 1} | {p['both']} | {p['only_a']} | {p['only_b']} | {p['neither']} |"
            )
    n = report["episodes"]
    lines.append("")
    lines.append(
        f"{n} {report['split']} episodes of {report['env']['id']} ({report['env']['config']}), seeds "
        f"{report['seeds'][0]}–{report['seeds'][-1]}, the same for every policy; mean [95 % bootstrap CI]. "
        "time_to_goal over successful episodes; train wall time includes the imitation a model started from."
        + (
            " Paired: episodes both policies succeed in, only one, neither; training seed k is the k-th of "
            "[policy, *other_seeds] (the expert has one)."
            if paired
            else ""
        )
    )
    return "\n".join(lines) + "\n"


def plot_bars(report: dict[str, Any], path: Path) -> None:
    names = list(report["policies"])
    fig, axes = plt.subplots(1, len(_PLOT_METRICS), figsize=(4 * len(_PLOT_METRICS), 3.6))
    for ax, metric in zip(axes, _PLOT_METRICS):
        stats = [report["policies"][n]["summary"][metric] for n in names]
        means = np.array([s["mean"] for s in stats], dtype=float)
        lo = np.array([s["ci_low"] for s in stats], dtype=float)
        hi = np.array([s["ci_high"] for s in stats], dtype=float)
        ax.bar(names, means, yerr=[np.nan_to_num(means - lo), np.nan_to_num(hi - means)], capsize=4, color="#6a8caf")
        ax.set_title(f"{metric} (95 % CI)")
        ax.set_ylim(0, 1)
        plt.setp(ax.get_xticklabels(), rotation=30, ha="right", rotation_mode="anchor")
    fig.tight_layout()
    _save(fig, path)


def plot_trajectories(env_spec: Any, results: dict[str, list[EpisodeResult]], seeds: list[int], path: Path) -> None:
    """Top-down view of the first episodes: floor map (dark), clutter without a vertical gap (brown),
    hanging (blue) and low (green) obstacles, the route, and every policy's trajectory."""
    env = make_env(env_spec)
    cols = min(len(seeds), 2)
    rows = math.ceil(len(seeds) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(7 * cols, 4.5 * rows), squeeze=False)
    try:
        for ax, seed in zip(axes.ravel(), seeds):
            env.reset(seed=seed)
            world = env.unwrapped.world
            fm = world.floor_map
            img = np.full(fm.occupancy.shape + (3,), 1.0)
            prims = world.primitives
            for kinds, colour in (((Kind.HANGING,), (0.75, 0.8, 1.0)), ((Kind.LOW,), (0.7, 0.9, 0.7))):
                mask = rasterize(
                    prims, fm.shape, fm.resolution, fm.origin,
                    box_mask=np.isin(prims.box_kinds, kinds), cylinder_mask=np.isin(prims.cylinder_kinds, kinds),
                )  # fmt: skip
                img[mask] = colour  # spans that leave a vertical gap: hanging (blue), low (green)
            img[world.occupancy.occupancy] = (0.8, 0.65, 0.5)
            img[fm.occupancy] = (0.2, 0.2, 0.2)
            rows_, cols_ = fm.shape
            extent = (
                fm.origin[0],
                fm.origin[0] + cols_ * fm.resolution,
                fm.origin[1],
                fm.origin[1] + rows_ * fm.resolution,
            )
            ax.imshow(img, origin="lower", extent=extent, interpolation="nearest")
            ax.plot(world.route[:, 0], world.route[:, 1], "--", color="#3a3", lw=1, label="route")
            for name, res in results.items():
                r = next(x for x in res if x.seed == seed)
                end = "goal" if r.success else ("collision" if r.collision else "timeout")
                ax.plot(r.trajectory[:, 0], r.trajectory[:, 1], lw=1.5, label=f"{name} ({end})")
            ax.plot(*world.start[:2], "bo")
            ax.plot(*world.goal[:2], "g*", ms=12)
            ax.set_title(f"seed {seed}")
            ax.set_aspect("equal")
            ax.legend(fontsize=7, loc="best")
        for ax in axes.ravel()[len(seeds) :]:
            ax.axis("off")
    finally:
        env.close()
    fig.tight_layout()
    _save(fig, path)


def training_curve(folder: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """``(env steps, rollout/ep_rew_mean)`` from SB3's ``progress*.csv`` files of a run (a resumed run
    keeps each earlier part as ``progress.<k>.csv``)."""
    xs, ys = [], []
    for path in sorted(folder.glob("progress*.csv")):
        with path.open(newline="") as fh:
            for row in csv.DictReader(fh):
                x, y = row.get("time/total_timesteps"), row.get("rollout/ep_rew_mean")
                if x and y:
                    xs.append(float(x))
                    ys.append(float(y))
    if not xs:
        return None
    order = np.argsort(xs, kind="stable")
    return np.asarray(xs)[order], np.asarray(ys)[order]


def plot_learning_curves(runs: list[str], path: Path) -> bool:
    """Held-out success rate and training return against env steps (SB3 runs), and the held-out
    action error per round (imitation runs). Returns False when no run has logs."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.6))
    drawn = False
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, run in enumerate(runs):
        folder = Path(run)
        style = {"label": folder.name, "color": colors[i % len(colors)]}  # one colour a run in every panel
        evals = folder / "evaluations.npz"
        if evals.is_file():
            with np.load(evals) as d:
                if "successes" in d:
                    axes[0].plot(d["timesteps"], d["successes"].mean(axis=1), marker="o", **style)
                    drawn = True
        curve = training_curve(folder)
        if curve is not None:
            axes[1].plot(*curve, **style)
            drawn = True
        log = folder / "imitation_log.json"
        if log.is_file():
            rounds = json.loads(log.read_text())
            axes[2].plot([r["round"] for r in rounds], [r["val_error"] for r in rounds], marker="o", **style)
            drawn = True
    axes[0].set(title="held-out success rate", xlabel="env steps")
    axes[1].set(title="training episode return", xlabel="env steps")
    axes[2].set(title="imitation: held-out action MSE", xlabel="DAgger round (0 = BC)")
    for ax in axes[:2]:
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    for ax in axes:
        if ax.lines:
            ax.legend(fontsize=7)
    fig.tight_layout()
    if drawn:
        _save(fig, path)
    plt.close(fig)
    return drawn


def seed_iqm(runs: list[list[EpisodeResult]], samples: int, seed: int) -> dict[str, Any]:
    """IQM and stratified-bootstrap 95 % CI over (training seed x episode) scores of the rate metrics,
    and each training seed's own mean (``per_seed``, in the order of ``runs``)."""
    out: dict[str, Any] = {"runs": len(runs)}
    for m in ("success", "spl", "soft_spl", "collision"):
        scores = np.array([[r.metric(m) for r in run] for run in runs])
        value, lo, hi = iqm_ci(scores, samples=samples, seed=seed)
        out[m] = {"iqm": value, "ci_low": lo, "ci_high": hi, "per_seed": [float(x) for x in scores.mean(axis=1)]}
    return out


def _save(fig: Any, path: Path) -> None:
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=110, metadata={"Software": None})
    plt.close(fig)
    tmp.replace(path)


def compare(cfg: CompareConfig) -> Path:
    """Evaluate every policy of ``cfg`` on the same seeds and write the report; returns its folder."""
    out = Path(cfg.out_dir) / cfg.name
    out.mkdir(parents=True, exist_ok=True)
    seeds = split_seeds(cfg.split, cfg.episodes, cfg.offset)
    report: dict[str, Any] = {
        "config": to_dict(cfg),
        "env": to_dict(cfg.env),
        "split": cfg.split,
        "episodes": len(seeds),
        "seeds": seeds,
        "policies": {},
    }
    models: dict[str, list[list[EpisodeResult]]] = {}  # each policy's episodes, then its other seeds'
    for entry in cfg.policies:
        t0 = time.perf_counter()
        res = evaluate(entry.policy, cfg.env, seeds, workers=cfg.workers, policy_seed=cfg.seed)
        report["policies"][entry.name] = {
            "policy": entry.policy,
            "summary": summarise(res, samples=cfg.bootstrap_samples, seed=cfg.seed),
            "training": training_info(entry.policy),
            "eval_wall_time_s": time.perf_counter() - t0,
            "episodes": [r.to_json(trajectory=False) for r in res],
        }
        models[entry.name] = [res]
        if entry.other_seeds:
            others = [evaluate(p, cfg.env, seeds, workers=cfg.workers) for p in entry.other_seeds]
            models[entry.name] += others
            report["policies"][entry.name]["over_training_seeds"] = seed_iqm(
                models[entry.name], cfg.bootstrap_samples, cfg.seed
            )
            report["policies"][entry.name]["other_seed_episodes"] = [
                {"policy": p, **{k: [bool(getattr(r, k)) for r in run] for k in ("success", "collision", "timeout")}}
                for p, run in zip(entry.other_seeds, others, strict=True)
            ]
        s = report["policies"][entry.name]["summary"]
        print(
            f"{entry.name:>16}: success {s['success']['mean']:.2f}, collision {s['collision']['mean']:.2f}, "
            f"SPL {s['spl']['mean']:.2f} ({len(res)} episodes, {time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    report["paired"] = paired_table(models)
    atomic_write_text(out / "results.json", json.dumps(json_safe(report), indent=1))
    atomic_write_text(out / "results.md", markdown_table(report))
    plot_bars(report, out / "bars.png")
    if cfg.trajectory_episodes:
        own = {name: runs[0] for name, runs in models.items()}  # each policy's own (first) model
        plot_trajectories(cfg.env, own, seeds[: cfg.trajectory_episodes], out / "trajectories.png")
    if cfg.training_runs:
        plot_learning_curves(list(cfg.training_runs), out / "learning_curves.png")
    if cfg.videos:
        for entry in cfg.policies:
            record_video(entry.policy, cfg.env, seeds[0], str(out / "videos" / f"{entry.name}.mp4"), cfg.seed)
    return out
