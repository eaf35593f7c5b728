"""Choosing a DAgger run's model on held-out worlds (select_episodes, ``falter select``)."""

from __future__ import annotations

import io
import json
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from falter_gym.agents import compare, evaluation, selection
from falter_gym.agents.config import TRAINING_EVAL_OFFSET, EnvSpec, ImitateConfig, load_run_config
from falter_gym.agents.imitate import (
    ROUND_STRIDE,
    imitate,
    round_worlds,
    training_world_offsets,
    warn_on_shared_worlds,
)
from falter_gym.agents.metrics import EpisodeResult
from falter_gym.agents.policies import SB3Policy, vecnormalize_path
from falter_gym.agents.train import TRAIN_SEED_STRIDE
from falter_gym.cli import main
from tests.test_agents import HALL_ENV, imitate_cfg


def _episode(seed: int, success: bool, collision: bool) -> EpisodeResult:
    return EpisodeResult(
        seed=seed, success=success, collision=collision, timeout=not (success or collision), steps=10, dt=0.1,
        path_length=5.0, shortest_path_length=4.0, start_distance=4.0, final_distance=0.0 if success else 2.0,
        min_clearance=0.5, trajectory=np.zeros((11, 3)),
    )  # fmt: skip


def test_candidates_are_the_nearly_alone_learners_and_the_final_model() -> None:
    """Model r - 1 flew round r: of betas 0.5, 0.25, 0.03, 0.0 (rounds 1-4) and select_max_beta 0.05, the
    learners of rounds 3 and 4 (models 2 and 3) and the final model 4."""
    log = [{"round": r, "beta": b} for r, b in enumerate([1.0, 0.5, 0.25, 0.03, 0.0])]
    assert selection.candidates(log, 0.05) == [2, 3, 4]
    assert selection.candidates(log, 1.0) == [0, 1, 2, 3, 4]
    assert selection.candidates(log, 0.0) == [3, 4]
    with pytest.raises(ValueError, match="DAgger rounds"):
        selection.candidates(log[:1], 0.05)


def test_validation_picks_the_most_successes_then_fewest_collisions_then_the_later(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Scripted episodes (success, collision) on 4 held-out seeds: models 1 and 2 both succeed twice, 2
    collides once less; model 3 ties model 2 exactly, so the later one (3) is picked."""
    outcomes = {
        0: [(True, False), (False, True), (False, True), (False, True)],
        1: [(True, False), (True, False), (False, True), (False, True)],
        2: [(True, False), (True, False), (False, True), (False, False)],
        3: [(False, False), (True, False), (True, False), (False, True)],
    }
    for m in outcomes:
        selection.kept_model(tmp_path, m).write_bytes(b"")
    calls: list[tuple[str, list[int]]] = []

    def scripted(policy: str, env: EnvSpec, seeds: list[int], workers: int = 1) -> list[EpisodeResult]:
        calls.append((policy, list(seeds)))
        model = int(Path(policy).stem.removeprefix("round"))
        return [_episode(s, *o) for s, o in zip(seeds, outcomes[model], strict=True)]

    monkeypatch.setattr(selection, "evaluate", scripted)
    first = evaluation.SPLIT_FIRST_SEED["test"] + TRAINING_EVAL_OFFSET
    result = selection.validate_models(tmp_path, [0, 1, 2], EnvSpec(), 4)
    assert result["seeds"] == [first, first + 1, first + 2, first + 3]
    assert all(seeds == result["seeds"] for _, seeds in calls)  # every model on the same held-out worlds
    assert result["selected"] == 2
    assert result["models"][1]["success"] == 0.5 and result["models"][1]["collision"] == 0.5
    assert result["models"][2]["timeout"] == 0.25
    assert selection.validate_models(tmp_path, [0, 1, 2, 3], EnvSpec(), 4)["selected"] == 3
    with pytest.raises(FileNotFoundError, match="round7.zip"):
        selection.validate_models(tmp_path, [2, 7], EnvSpec(), 4)
    with pytest.raises(ValueError, match="select_episodes 0"):
        selection.validate_models(tmp_path, [2], EnvSpec(), 0)


@pytest.fixture(scope="module")
def dagger_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, ImitateConfig]:
    """A BC run and a 3-round DAgger run from its data with select_episodes=2 (rounds kept)."""
    tmp_path = tmp_path_factory.mktemp("runs")
    base = imitate(imitate_cfg(tmp_path, epochs=3))
    cfg = imitate_cfg(tmp_path, name="val", method="dagger", dataset=str(base.with_name("dataset.npz")), rounds=3,
                      episodes_per_round=1, epochs=2, round_epochs=1, beta0=0.5, beta_decay=0.0,
                      select_episodes=2)  # fmt: skip
    return base, imitate(cfg), cfg


def test_dagger_selects_on_held_out_worlds_and_falter_select_repeats_it_on_the_finished_run(
    dagger_run: tuple[Path, Path, ImitateConfig], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """select_episodes: every candidate flies the same held-out episodes through falter evaluate's code
    path (recomputed here: the same outcomes), model.zip is the pick; ``falter select`` on the finished
    run makes the same pick into a new folder whose config and summary account for it."""
    base, path, cfg = dagger_run
    run = path.parent
    log = json.loads((run / "imitation_log.json").read_text())
    result = json.loads((run / selection.VALIDATION_FILE).read_text())
    assert [int(m) for m in result["models"]] == selection.candidates(log, cfg.select_max_beta) == [1, 2, 3]
    assert not (run / "selection.json").exists()  # no rollout selection without select_rollouts
    seeds = evaluation.split_seeds("test", 2, TRAINING_EVAL_OFFSET)
    assert result["seeds"] == seeds
    for m, score in result["models"].items():
        again = evaluation.evaluate(str(run / "rounds" / f"round{m}.zip"), EnvSpec(**HALL_ENV), seeds)
        assert [e["success"] for e in score["episodes"]] == [r.success for r in again]
        assert [e["steps"] for e in score["episodes"]] == [r.steps for r in again]
    best = max((s["success"], -s["collision"], int(m)) for m, s in result["models"].items())
    assert result["selected"] == best[2]
    chosen = run / "rounds" / f"round{result['selected']}.zip"
    assert path.read_bytes() == chosen.read_bytes()
    assert vecnormalize_path(path).read_bytes() == vecnormalize_path(chosen).read_bytes()
    summary = json.loads((run / "train_summary.json").read_text())
    assert summary["selected_round"] == result["selected"] and summary["wall_time_s"] > result["wall_time_s"]

    assert main(["select", str(run), "--episodes", "2", "--name", "val_again"]) == 0
    assert f"selected: model {result['selected']}" in capsys.readouterr().out
    out = run.parent / "val_again"
    again = json.loads((out / selection.VALIDATION_FILE).read_text())
    assert again["selected"] == result["selected"] and again["source"] == str(run)
    assert {m: s["episodes"] for m, s in again["models"].items()} == {
        m: s["episodes"] for m, s in result["models"].items()
    }
    assert (out / "model.zip").read_bytes() == chosen.read_bytes()
    resolved = load_run_config(ImitateConfig, str(out / "config.yaml"), "agents")
    assert (resolved.name, resolved.select_episodes, resolved.rounds) == ("val_again", 2, 3)
    for saved in ("env.yaml", "expert.yaml"):  # the run's resolved presets come along
        assert (out / saved).read_bytes() == (run / saved).read_bytes()
    new_summary = json.loads((out / "train_summary.json").read_text())
    assert new_summary["wall_time_s"] == pytest.approx(summary["wall_time_s"] + again["wall_time_s"])
    assert new_summary["selected_from"] == str(run)
    with pytest.raises(FileExistsError, match="val_again"):
        selection.select_run(run, 2, "val_again")
    with pytest.raises(ValueError, match="kept no round models"):
        selection.select_run(base.parent, 2, "nothing")  # a BC run keeps no rounds
    with pytest.raises(ValueError, match="select_episodes"):
        imitate_cfg(tmp_path, select_episodes=5)  # method bc


def test_weight_average_of_kept_rounds_is_their_mean_and_loads(
    dagger_run: tuple[Path, Path, ImitateConfig], tmp_path: Path
) -> None:
    """average_weights (``falter average``): every float tensor is the mean of the models' (hand-computed from their
    policy.pth), the last model's normaliser is kept, the result loads and acts; models of another
    architecture are refused by name."""
    import torch

    _, path, _ = dagger_run
    kept = [path.parent / "rounds" / f"round{m}.zip" for m in (1, 2, 3)]
    out = tmp_path / "avg" / "model.zip"
    assert main(["average", *map(str, kept), "--out", str(out)]) == 0
    weights = []
    for model in [*kept, out]:
        with zipfile.ZipFile(model) as zf, zf.open("policy.pth") as fh:
            weights.append(torch.load(fh, map_location="cpu", weights_only=True))
    *members, mean = weights
    assert list(mean) == list(members[0])
    for k, v in mean.items():
        torch.testing.assert_close(v, (members[0][k] + members[1][k] + members[2][k]) / 3)
    assert not torch.equal(members[0]["log_std"], members[2]["log_std"])  # (an average of distinct models)
    assert vecnormalize_path(out).read_bytes() == vecnormalize_path(kept[-1]).read_bytes()
    # Its training is its one run's, counted once and whole (compare's train wall column reads it).
    run_summary = json.loads((path.parent / "train_summary.json").read_text())
    info = compare.training_info(str(out))
    assert info is not None and info["algo"] == "average" and info["runs"] == [str(path.parent)]
    assert info["wall_time_s"] == run_summary["wall_time_s"] + run_summary.get("init_wall_time_s", 0.0)
    assert info["averaged"] == [str(m) for m in kept]
    inside = path.parent / "model_avg.zip"  # averaged into its run's folder: the run's own summary stays
    assert main(["average", *map(str, kept), "--out", str(inside)]) == 0
    assert json.loads((path.parent / "train_summary.json").read_text()) == run_summary
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    action, _ = SB3Policy.load(out, env).predict(env.reset(seed=0)[0])
    assert action.shape == (4,)
    env.close()
    # A model whose weights have other shapes (one tensor cut short) is refused, naming its file.
    other = tmp_path / "other.zip"
    with zipfile.ZipFile(kept[0]) as src, zipfile.ZipFile(other, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "policy.pth":
                w = torch.load(io.BytesIO(data), weights_only=True)
                w["log_std"] = w["log_std"][:2]
                buf = io.BytesIO()
                torch.save(w, buf)
                data = buf.getvalue()
            dst.writestr(info, data)
    with pytest.raises(ValueError, match="other.zip"):
        selection.average_weights([kept[0], other], tmp_path / "bad.zip")


def test_dagger_rounds_past_the_run_seeds_block_of_worlds_warn_and_name_the_shared_seed() -> None:
    """dagger_teach_s41 (12 rounds 10 000 worlds apart, then the select rollouts) flies rounds 10-12 and the
    rollouts in the next run seed's block of TRAIN_SEED_STRIDE = 100 000 worlds: warned, flown as before."""
    cfg = load_run_config(ImitateConfig, "dagger_teach_s41", "agents")
    blocks = training_world_offsets(cfg)
    assert blocks[0] == range(cfg.expert_episodes) and blocks[3] == range(3 * ROUND_STRIDE, 3 * ROUND_STRIDE + 100)
    assert len(blocks) == cfg.rounds + 2 and blocks[-1] == round_worlds(cfg, cfg.rounds + 1)
    assert [b.start for b in blocks if b.start >= TRAIN_SEED_STRIDE] == [100_000, 110_000, 120_000, 130_000]
    with pytest.warns(UserWarning, match=r"4 of the run's 14 world blocks .* seed=1's run"):
        warn_on_shared_worlds(cfg)
    short = load_run_config(ImitateConfig, "dagger_teach_s41", "agents", ["rounds=8"])
    crowded = load_run_config(ImitateConfig, "dagger_teach_s41", "agents", ["rounds=8", "expert_episodes=10001"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warn_on_shared_worlds(short)  # 10 blocks (rounds 0..8 and the rollouts) within 100 000 worlds
    with pytest.warns(UserWarning, match="expert_episodes=10001.* flown in two blocks"):
        warn_on_shared_worlds(crowded)
    with pytest.raises(ValueError, match="rounds 0..9"):
        round_worlds(short, 10)
