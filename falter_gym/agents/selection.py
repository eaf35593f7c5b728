"""Choosing a DAgger run's model among its kept rounds (``select_rollouts``, ``select_episodes``).

A DAgger run keeps every round's learner under ``rounds/`` (``rounds/round{m}.zip``: model ``m`` is the
learner after fit ``m``; model ``m`` flew round ``m + 1``'s rollouts, the final model is ``rounds``). The
candidates are the models whose rollouts the expert flew a share ``beta <= select_max_beta`` of, and the
final model. Two yardsticks:

- ``select_rollouts``: each candidate's own DAgger rollouts on training worlds (the final one flies
  ``select_rollouts`` more); free, since the rounds fly them anyway, but on 100 training worlds of one
  round each, and capped at ``max_episode_steps``;
- ``select_episodes``: each candidate flies the same held-out worlds, the test split from
  :data:`~falter_gym.agents.config.TRAINING_EVAL_OFFSET` (those ``falter train``'s EvalCallback watches,
  never the reported ones from offset 0), to the env's own step limit, through the code path of
  ``falter evaluate`` (:func:`falter_gym.agents.evaluation.evaluate`): SB3's ``best_model`` of an
  EvalCallback, for imitation.

:func:`select_run` applies the second to a finished run (``falter select``), into a new run folder whose
config is the run's with ``select_episodes`` set: what one ``falter imitate`` would have run (its training
is deterministic for a seed, its validation flies the same episodes).
"""

from __future__ import annotations

import dataclasses
import io
import json
import time
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from falter_gym.agents.config import (
    RESOLVED_ENV_FILE,
    RESOLVED_EXPERT_FILE,
    TRAINING_EVAL_OFFSET,
    EnvSpec,
    ImitateConfig,
    load_run_config,
)
from falter_gym.agents.evaluation import evaluate, split_seeds
from falter_gym.agents.policies import vecnormalize_path
from falter_gym.config import atomic_write_bytes, atomic_write_text, save_yaml

#: Every candidate's held-out episodes (``select_episodes``), beside the run's model.
VALIDATION_FILE = "validation.json"
#: The kept rounds' folder inside a run.
KEPT_DIR = "rounds"
#: The member of an SB3 model zip that holds the policy's weights.
POLICY_MEMBER = "policy.pth"


def kept_model(kept: Path, model: int) -> Path:
    """The file of kept model ``model`` (round number) in the folder ``kept``."""
    return kept / f"round{model}.zip"


def candidates(log: list[dict[str, Any]], max_beta: float) -> list[int]:
    """The models a selection weighs, in order: of the DAgger rounds in ``log`` (``imitation_log.json``'s
    entries, round 0 first, each with its ``beta``), the learner of each round flown with ``beta <=
    max_beta`` (model ``round - 1``), and the final model (the last round's number)."""
    if len(log) < 2:
        raise ValueError(f"a selection needs DAgger rounds; the log holds {len(log)} (round 0 only)")
    flown = [int(e["round"]) - 1 for e in log[1:] if float(e["beta"]) <= max_beta]
    return [*flown, int(log[-1]["round"])]


def validate_models(kept: Path, models: list[int], env: EnvSpec, episodes: int, workers: int = 1) -> dict[str, Any]:
    """Each of ``models`` (kept under ``kept``) on the same ``episodes`` held-out episodes (test split from
    TRAINING_EVAL_OFFSET), ``workers`` processes. Returns ``{"seeds", "models": {m: {"success",
    "collision", "timeout", "spl", "episodes"}}, "selected", "wall_time_s"}``: rates and mean SPL over the
    episodes, each episode's seed, outcome and steps; ``selected`` the highest success, then the fewest
    collisions, then the later model."""
    if episodes < 1:
        raise ValueError(f"select_episodes {episodes}: allowed values: >= 1")
    missing = [str(kept_model(kept, m)) for m in models if not kept_model(kept, m).is_file()]
    if missing:
        raise FileNotFoundError(f"kept models missing: {', '.join(missing)}")
    seeds = split_seeds("test", episodes, TRAINING_EVAL_OFFSET)
    t0 = time.perf_counter()
    scores: dict[int, dict[str, Any]] = {}
    for m in models:
        results = evaluate(str(kept_model(kept, m)), env, seeds, workers=workers)
        scores[m] = {
            "success": float(np.mean([r.success for r in results])),
            "collision": float(np.mean([r.collision for r in results])),
            "timeout": float(np.mean([r.timeout for r in results])),
            "spl": float(np.mean([r.spl for r in results])),
            "episodes": [
                {"seed": r.seed, "success": r.success, "collision": r.collision, "steps": r.steps} for r in results
            ],
        }
    selected = max(scores, key=lambda m: (scores[m]["success"], -scores[m]["collision"], m))
    return {"seeds": seeds, "models": scores, "selected": selected, "wall_time_s": time.perf_counter() - t0}


def install_model(chosen: Path, out: Path) -> None:
    """Copy the kept model ``chosen`` and its normaliser, as written, to ``out/model.zip`` (atomically)."""
    atomic_write_bytes(out / "model.zip", chosen.read_bytes())
    atomic_write_bytes(out / "model_vecnormalize.pkl", vecnormalize_path(chosen).read_bytes())


def average_weights(models: Sequence[Path], path: Path) -> Path:
    """The uniform average of the policy weights of ``models`` (SB3 ``.zip`` files of one architecture,
    such as a run's kept rounds), saved as ``path``: the last model's zip with its ``policy.pth``
    replaced (its other members kept as they are), and the last model's normaliser beside it. The
    average of the iterates of one constant-learning-rate run is SWA (Izmailov et al. 2018); each round
    fine-tunes the previous model, so the kept rounds are such iterates. Raises ValueError when the
    models' weights do not match in names and shapes. Returns ``path``."""
    if not models:
        raise ValueError("average_weights needs at least one model")
    weights = []
    for model in models:
        with zipfile.ZipFile(model) as zf, zf.open(POLICY_MEMBER) as fh:
            weights.append(torch.load(fh, map_location="cpu", weights_only=True))
    first = weights[0]
    for model, w in zip(models, weights, strict=True):
        if list(w) != list(first) or any(w[k].shape != first[k].shape for k in first):
            raise ValueError(f"{model}: its policy weights differ in names or shapes from {models[0]}'s")
    mean = {
        k: torch.stack([w[k] for w in weights]).mean(dim=0) if first[k].is_floating_point() else weights[-1][k]
        for k in first
    }
    buffer = io.BytesIO()
    torch.save(mean, buffer)
    out = io.BytesIO()
    with zipfile.ZipFile(models[-1]) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            dst.writestr(info, buffer.getvalue() if info.filename == POLICY_MEMBER else src.read(info))
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(vecnormalize_path(path), vecnormalize_path(models[-1]).read_bytes())
    atomic_write_bytes(path, out.getvalue())
    return path


def select_run(run: Path, episodes: int, name: str, workers: int = 1) -> Path:
    """``select_episodes`` applied to the finished DAgger run ``run``, which kept its rounds (trained with
    ``select_rollouts`` or ``select_episodes``): a new run folder ``name`` beside it with ``model.zip`` (the
    pick, copied from ``run/rounds/``), :data:`VALIDATION_FILE`, ``config.yaml`` (``run``'s with
    ``name`` and ``select_episodes``: the config one ``falter imitate`` making this pick would have run),
    ``run``'s resolved env and expert configs (where it saved them), and ``train_summary.json`` (``run``'s,
    its wall time plus the selection's). Returns the model's path."""
    run = Path(run)
    for needed in ("config.yaml", "imitation_log.json", "train_summary.json"):
        if not (run / needed).is_file():
            raise FileNotFoundError(f"{run} is not a finished imitation run: it has no {needed}")
    cfg = load_run_config(ImitateConfig, str(run / "config.yaml"), "agents")
    kept = run / KEPT_DIR
    if not kept.is_dir():
        raise ValueError(
            f"{run} kept no round models (trained with select_rollouts 0 and select_episodes 0): nothing to select"
        )
    out = run.parent / name
    if (out / "model.zip").exists():
        raise FileExistsError(f"{out} already holds a model; pick another name")
    log = json.loads((run / "imitation_log.json").read_text())
    result = validate_models(kept, candidates(log, cfg.select_max_beta), cfg.env, episodes, workers)
    result["source"] = str(run)
    out.mkdir(parents=True, exist_ok=True)
    save_yaml(
        dataclasses.replace(cfg, name=name, runs_dir=str(run.parent), select_episodes=episodes), out / "config.yaml"
    )
    for resolved in (RESOLVED_ENV_FILE, RESOLVED_EXPERT_FILE):
        if (run / resolved).is_file():
            atomic_write_bytes(out / resolved, (run / resolved).read_bytes())
    atomic_write_text(out / VALIDATION_FILE, json.dumps(result, indent=2))
    install_model(kept_model(kept, result["selected"]), out)
    summary = json.loads((run / "train_summary.json").read_text())
    summary.update(
        wall_time_s=summary["wall_time_s"] + result["wall_time_s"],
        selection_wall_time_s=result["wall_time_s"],
        selected_round=result["selected"],
        selected_from=str(run),
    )
    atomic_write_text(out / "train_summary.json", json.dumps(summary, indent=2))
    return out / "model.zip"
