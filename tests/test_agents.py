"""Training, imitation, evaluation and model files, on small budgets in a small hall world."""

from __future__ import annotations

import json
import shutil
import warnings
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from falter_gym.agents import evaluation
from falter_gym.agents.config import CompareConfig, EnvSpec, ImitateConfig, TrainConfig, load_run_config
from falter_gym.agents.imitate import Dataset, imitate
from falter_gym.agents.policies import ModelFileError, SB3Policy, vecnormalize_path
from falter_gym.agents.train import latest_checkpoint, save_model, train
from falter_gym.baselines.expert import ExpertConfig, load_expert_config
from falter_gym.cli import main
from falter_gym.config import ConfigError, build, load_yaml
from falter_gym.envs.config import EnvConfig
from tests.conftest import HALL

HALL_ENV = {
    "id": "falter_gym/Rooms-v0",
    "config": "default",
    "overrides": {"scenario": "map", "map_text": HALL, "map_cell_size": 0.5},
    "max_episode_steps": 200,  # the hall takes the expert ~110 steps; untrained policies hover to the limit
}
SMALL_NET = {"features_dim": 16, "net_arch": [16]}


def train_cfg(tmp_path: Path, **extra: object) -> TrainConfig:
    data = {
        "name": "t", "runs_dir": str(tmp_path), "env": HALL_ENV, "n_envs": 2, "vec_env": "dummy",
        "total_timesteps": 256, "policy": SMALL_NET, "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
        "eval_freq": 0, "checkpoint_freq": 128, "progress_bar": False,
    }  # fmt: skip
    data.update(extra)
    return build(TrainConfig, data)


def test_train_writes_a_model_that_loads_and_predicts_and_resume_continues(tmp_path: Path) -> None:
    cfg = train_cfg(tmp_path)
    path = train(cfg)
    run = path.parent
    assert {"config.yaml", "env.yaml", "model.zip", "model_vecnormalize.pkl", "train_summary.json", "progress.csv"} <= {
        p.name for p in run.iterdir()
    }
    assert list(run.glob("events.out.tfevents.*"))  # TensorBoard
    assert latest_checkpoint(run / "checkpoints").name == "rl_model_256_steps.zip"
    # The saved config is the resolved config: loading it gives the same run.
    assert build(TrainConfig, load_yaml(run / "config.yaml")) == cfg
    env = evaluation.make_env(cfg.env)
    policy = SB3Policy.load(path, env)
    assert policy.normalizer is not None and policy.normalizer.norm_obs_keys == ["state"]
    obs, _ = env.reset(seed=1_000_000)
    action, _ = policy.predict(obs)
    assert action.shape == (4,) and np.all(np.abs(action) <= 1.0)
    env.close()
    with pytest.raises(FileExistsError, match="--resume"):
        train(cfg)

    resumed = build(TrainConfig, {**yaml.safe_load((run / "config.yaml").read_text()), "total_timesteps": 384})
    train(resumed, resume=True)
    summary = json.loads((run / "train_summary.json").read_text())
    assert summary["timesteps"] == 384 and summary["resumed"]
    assert latest_checkpoint(run / "checkpoints").name == "rl_model_384_steps.zip"
    assert (run / "progress.0.csv").is_file()  # the first part's log is kept


def test_resume_flies_new_worlds_after_the_checkpoints_place_in_the_world_sequence(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each checkpoint records how many worlds each training env had begun; ``--resume`` goes on after them
    (the first part's worlds are not flown again), and without that record it warns."""
    from falter_gym.agents.envs import SplitSeeds
    from falter_gym.agents.train import seeds_state_path

    short = {**HALL_ENV, "max_episode_steps": 20}  # several episodes per env in 128 steps
    run = train(train_cfg(tmp_path, env=short, total_timesteps=128, checkpoint_freq=128)).parent
    checkpoint = latest_checkpoint(run / "checkpoints")
    resets = json.loads(seeds_state_path(checkpoint).read_text())
    assert len(resets) == 2 and min(resets) >= 3  # each env's own count of begun worlds

    seeds: list[int] = []
    real = SplitSeeds.reset

    def spy(self: SplitSeeds, *, seed: int | None = None, options: dict | None = None) -> object:
        if seed is None:
            seeds.append(self.next_seed())
        return real(self, seed=seed, options=options)

    monkeypatch.setattr(SplitSeeds, "reset", spy)
    resumed = build(TrainConfig, {**load_yaml(run / "config.yaml"), "total_timesteps": 192})
    train(resumed, resume=True)
    first_part = {SplitSeeds(gym.make("falter_gym/Rooms-v0"), "train", i, 2).next_seed() for i in (0, 1)}
    assert seeds and not first_part & set(seeds)  # the first worlds of each env are not flown again
    base = min(first_part)
    assert sorted(seeds[:2]) == [base + 2 * resets[0], base + 1 + 2 * resets[1]]

    seeds_state_path(latest_checkpoint(run / "checkpoints")).unlink()
    again = build(TrainConfig, {**load_yaml(run / "config.yaml"), "total_timesteps": 256})
    with pytest.warns(UserWarning, match="world sequences again"):
        train(again, resume=True)


def test_target_kl_ends_a_ppo_update_early_and_is_validated(tmp_path: Path) -> None:
    """ppo.target_kl reaches SB3's PPO: with one minibatch per epoch, a bound no step keeps under ends the
    update in its second epoch (the first measures the KL before its step: 0), so 2 of its 4 epochs count
    in SB3's ``_n_updates``; without it all 4 run. A negative bound is refused."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from falter_gym.agents.train import build_model

    updates = {}
    for target_kl in (None, 1e-12):
        ppo = {"n_steps": 32, "batch_size": 32, "n_epochs": 4, "target_kl": target_kl}
        cfg = train_cfg(tmp_path, ppo=ppo, n_envs=1)
        model = build_model(cfg, DummyVecEnv([lambda spec=cfg.env: evaluation.make_env(spec)]))
        assert model.target_kl == target_kl
        model.learn(total_timesteps=32)
        updates[target_kl] = model._n_updates
    assert updates == {None: 4, 1e-12: 2}
    with pytest.raises(ConfigError, match="ppo.target_kl"):
        train_cfg(tmp_path, ppo={"target_kl": -0.01})


def test_held_out_evaluation_uses_test_seeds_every_time(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from falter_gym.agents.envs import SplitSeeds

    used: list[int] = []
    real_reset = SplitSeeds.reset

    def spy(self, *, seed=None, options=None):  # type: ignore[no-untyped-def]
        if self.base == 1_000_000:
            used.append(self.next_seed() if seed is None else seed)
        return real_reset(self, seed=seed, options=options)

    monkeypatch.setattr(SplitSeeds, "reset", spy)
    path = train(train_cfg(tmp_path, total_timesteps=128, eval_freq=64, n_eval_episodes=2, checkpoint_freq=0))
    # Two evaluations, each on the same two held-out worlds (plus the VecEnv's auto-reset after the last
    # episode), disjoint from the reported evaluations' seeds 10^6 + k.
    assert used[:3] == [1_500_000, 1_500_001, 1_500_000] and used[3:6] == [1_500_000, 1_500_001, 1_500_000]
    with np.load(path.parent / "evaluations.npz") as d:
        assert d["timesteps"].tolist() == [64, 128]
        lengths = d["ep_lengths"]
    assert lengths.shape == (2, 2) and lengths.max() <= 200
    # The best model comes with the state statistics it needs.
    assert (path.parent / "best" / "best_model.zip").is_file()
    assert (path.parent / "best" / "best_model_vecnormalize.pkl").is_file()


def test_split_seeds_wrapper_sequences() -> None:
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    from falter_gym.agents.envs import SplitSeeds

    wrapped = SplitSeeds(env, "test", first=3, stride=2, cycle=2)
    seeds = []
    for _ in range(3):
        seeds.append(wrapped.next_seed())
        wrapped.reset()
    assert seeds == [1_000_003, 1_000_005, 1_000_003]
    with pytest.raises(ValueError, match="allowed values: train, test"):
        SplitSeeds(env, "val", 0)
    env.close()


def imitate_cfg(tmp_path: Path, **extra: object) -> ImitateConfig:
    data = {
        "name": "bc", "runs_dir": str(tmp_path), "env": HALL_ENV, "policy": SMALL_NET, "expert_episodes": 2,
        "validation_episodes": 1, "epochs": 25, "batch_size": 64, "learning_rate": 1e-3, "max_episode_steps": 150,
    }  # fmt: skip
    data.update(extra)
    return build(ImitateConfig, data)


def test_bc_lowers_held_out_action_error_and_dagger_aggregates(tmp_path: Path) -> None:
    path = imitate(imitate_cfg(tmp_path, expert="teacher"))
    # Beside config.yaml, which names the presets, the values they resolved to.
    assert build(ExpertConfig, load_yaml(path.with_name("expert.yaml"))) == load_expert_config("teacher")
    assert build(ExpertConfig, load_yaml(path.with_name("expert.yaml"))) != load_expert_config("default")
    env_cfg = build(EnvConfig, load_yaml(path.with_name("env.yaml")))
    assert (env_cfg.scenario, env_cfg.map_text, env_cfg.map_cell_size) == ("map", HALL, 0.5)
    log = json.loads(path.with_name("imitation_log.json").read_text())
    assert log[0]["val_error"] < 0.5 * log[0]["untrained_val_error"]
    data = Dataset.load(path.with_name("dataset.npz"))
    assert data.depth.dtype == np.uint8 and data.depth.shape[1:] == (1, 48, 64) and len(data) > 50
    assert np.all(np.abs(data.action) <= 1.0)

    # DAgger from the saved dataset: two rounds, the learner acting half of the time in the first; one
    # pass over the aggregate after round 1 (round_epochs), epochs passes after the last.
    dagger = imitate_cfg(tmp_path, name="dagger", method="dagger", dataset=str(path.with_name("dataset.npz")),
                         rounds=2, episodes_per_round=1, epochs=2, round_epochs=1, beta0=0.5)  # fmt: skip
    dpath = imitate(dagger)
    dlog = json.loads(dpath.with_name("imitation_log.json").read_text())
    assert [r["round"] for r in dlog] == [0, 1, 2] and dlog[1]["beta"] == 0.5
    assert dlog[2]["samples"] > dlog[1]["samples"] > dlog[0]["samples"] == len(data)
    assert [len(r["loss"]) for r in dlog] == [2, 1, 2]
    summary = json.loads(dpath.with_name("train_summary.json").read_text())
    assert 0.0 < summary["train_time_s"] < summary["wall_time_s"]

    # PPO fine-tunes the imitation model: the weights are copied exactly.
    ft = train(train_cfg(tmp_path, name="ft", total_timesteps=64, checkpoint_freq=0, init_from=str(dpath),
                         ppo={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "learning_rate": 0.0}))  # fmt: skip
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    a, b = SB3Policy.load(dpath, env), SB3Policy.load(ft, env)
    obs, _ = env.reset(seed=1_000_000)
    np.testing.assert_allclose(a.predict(obs)[0], b.predict(obs)[0], atol=1e-5)

    # Critic warm-up: with a real learning rate the actor (and its std, reset by init_log_std) stays
    # as imitated while the value head learns.
    warm = train(train_cfg(tmp_path, name="warm", total_timesteps=64, checkpoint_freq=0, init_from=str(dpath),
                           init_log_std=-2.0, critic_warmup_steps=64,
                           ppo={"n_steps": 32, "batch_size": 32, "n_epochs": 2, "learning_rate": 1e-3}))  # fmt: skip
    c = SB3Policy.load(warm, env)
    np.testing.assert_allclose(a.predict(obs)[0], c.predict(obs)[0], atol=1e-5)
    np.testing.assert_allclose(c.model.policy.log_std.detach().numpy(), -2.0)
    obs_t, _ = c.model.policy.obs_to_tensor(c.normalizer.normalize_obs(obs))
    assert not np.allclose(
        a.model.policy.predict_values(obs_t).detach().numpy(), c.model.policy.predict_values(obs_t).detach().numpy()
    )
    env.close()


def test_bad_model_files_give_clear_errors(tmp_path: Path) -> None:
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    with pytest.raises(ModelFileError, match="does not exist"):
        SB3Policy.load(tmp_path / "missing.zip", env)
    junk = tmp_path / "junk.zip"
    junk.write_bytes(b"not a zip at all")
    with pytest.raises(ModelFileError, match="not an SB3 model"):
        SB3Policy.load(junk, env)
    foreign = tmp_path / "foreign.zip"
    with zipfile.ZipFile(foreign, "w") as z:
        z.writestr("hello.txt", "a zip, but not a model")
    with pytest.raises(ModelFileError, match="not an SB3 model"):
        SB3Policy.load(foreign, env)
    truncated = tmp_path / "truncated.zip"
    good = train(train_cfg(tmp_path, total_timesteps=64, checkpoint_freq=0, ppo={"n_steps": 32, "batch_size": 32}))
    truncated.write_bytes(good.read_bytes()[:2000])
    with pytest.raises(ModelFileError):
        SB3Policy.load(truncated, env)
    env.close()
    other = evaluation.make_env(
        EnvSpec(**{**HALL_ENV, "overrides": {**HALL_ENV["overrides"], "sensor": {"width": 80, "height": 60}}})
    )
    with pytest.raises(ModelFileError, match="observation_space"):
        SB3Policy.load(good, other)
    other.close()
    bad_stats = vecnormalize_path(good)
    bad_stats.write_bytes(b"garbage")
    with pytest.raises(ModelFileError, match="VecNormalize"):
        SB3Policy.load(good, evaluation.make_env(EnvSpec(**HALL_ENV)))


def test_model_save_is_atomic(tmp_path: Path) -> None:
    class Failing:
        def save(self, path: Path) -> None:
            Path(path).write_bytes(b"half")
            raise OSError("disk full")

    target = tmp_path / "model.zip"
    with pytest.raises(OSError):
        save_model(Failing(), target)  # type: ignore[arg-type]
    assert not target.exists()


def test_atomically_written_files_get_a_plain_files_permissions(tmp_path: Path) -> None:
    """mkstemp's temporary files are 0o600; results, configs and datasets renamed from them must not be
    unreadable to the user's group and others where a plain ``open()`` would let them read."""
    import os

    from falter_gym.config import atomic_write_text

    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "results.json", "{}")
        depth, state = np.zeros((1, 1, 4, 4), np.uint8), np.zeros((1, 2), np.float32)
        data = Dataset(depth=depth, state=state, action=np.zeros((1, 4), np.float32), episode=np.zeros(1, np.int64))
        data.save(tmp_path / "dataset.npz")
    finally:
        os.umask(old)
    for name in ("results.json", "dataset.npz"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o644, name


def test_evaluate_expert_and_model_share_one_code_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    model = train(train_cfg(tmp_path, total_timesteps=64, checkpoint_freq=0, ppo={"n_steps": 32, "batch_size": 32}))
    seen = []
    real = evaluation.run_episode

    def spy(env, policy, seed, frames=None):  # type: ignore[no-untyped-def]
        seen.append(type(policy).__name__)
        return real(env, policy, seed, frames)

    monkeypatch.setattr(evaluation, "run_episode", spy)
    spec = EnvSpec(**HALL_ENV)
    expert = evaluation.evaluate("expert", spec, [1_000_000])
    learned = evaluation.evaluate(str(model), spec, [1_000_000])
    assert seen == ["FalterExpert", "SB3Policy"]
    assert expert[0].success  # the hall is free: the expert reaches the goal
    assert learned[0].steps >= 1
    with pytest.raises(ModelFileError, match="allowed values: expert"):
        evaluation.evaluate("nonsense", spec, [1])


def test_cli_evaluate_and_config_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--policy", "random", "--episodes", "2", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "1000000" in out and "1000001" in out and "collision" in out
    with pytest.raises(ConfigError, match="algo: 'dqn' is not allowed; allowed values: ppo, sac, td3"):
        load_run_config(TrainConfig, "ppo", "agents", ["algo=dqn"])
    with pytest.raises(ConfigError, match="unknown config key ppo.n_step"):
        load_run_config(TrainConfig, "ppo", "agents", ["ppo.n_step=3"])
    with pytest.raises(ConfigError, match="key=value"):
        load_run_config(TrainConfig, "ppo", "agents", ["total_timesteps"])
    with pytest.raises(ConfigError, match="unknown agents preset"):
        load_run_config(TrainConfig, "nope", "agents")


def test_compare_writes_consistent_report(tmp_path: Path) -> None:
    cfg = build(
        CompareConfig,
        {"name": "c", "out_dir": str(tmp_path), "env": HALL_ENV, "episodes": 2, "workers": 1, "videos": False,
         "trajectory_episodes": 1, "bootstrap_samples": 200,
         "policies": [{"name": "expert", "policy": "expert"},
                      {"name": "random", "policy": "random", "other_seeds": ["random"]}]},
    )  # fmt: skip
    from falter_gym.agents.compare import compare

    out = compare(cfg)
    report = json.loads((out / "results.json").read_text())
    assert report["seeds"] == [1_000_000, 1_000_001]
    for name in ("expert", "random"):
        eps = report["policies"][name]["episodes"]
        assert [e["seed"] for e in eps] == report["seeds"]
        assert report["policies"][name]["summary"]["success"]["mean"] == pytest.approx(
            np.mean([e["success"] for e in eps])
        )
    assert report["policies"]["expert"]["summary"]["success"]["mean"] == 1.0
    table = (out / "results.md").read_text()
    assert table.count("\n| ") == 6 and "| expert | 1.00 [1.00, 1.00]" in table
    # Paired successes on the same 2 seeds: the expert succeeds in both, random in neither; random's
    # other seed (position 1) has no expert counterpart, its episodes are kept per episode.
    assert report["paired"] == [
        {"a": "expert", "b": "random", "seed": 0, "both": 0, "only_a": 2, "only_b": 0, "neither": 0}
    ]
    assert "| expert | random | 1 | 0 | 2 | 0 | 0 |" in table
    other = report["policies"]["random"]["other_seed_episodes"]
    assert [o["policy"] for o in other] == ["random"] and other[0]["collision"] == [True, True]
    q = report["policies"]["random"]["over_training_seeds"]
    assert q["runs"] == 2 and q["collision"]["iqm"] == 1.0 and "IQM SPL" in table
    assert q["collision"]["per_seed"] == [1.0, 1.0] and q["success"]["per_seed"] == [0.0, 0.0]
    assert "| random | 2 | 0.00 [0.00, 0.00] | 0.00 [0.00, 0.00] | 1.00 [1.00, 1.00] | 0.00, 0.00 |" in table
    assert (out / "bars.png").stat().st_size > 0 and (out / "trajectories.png").is_file()
    assert not list(out.glob(".*tmp*"))


def test_frame_stacked_imitation_trains_loads_and_keeps_its_stack_in_the_recurrent_state(tmp_path: Path) -> None:
    """BC of a 3-frame policy: the model sees (3, 48, 64) depth and 45 state entries, SB3Policy.load finds
    the stack factor from the spaces and keeps the stack in predict's state (cleared at episode starts),
    the held-out action error falls, and PPO refuses frame_stack > 1 with a clear error."""
    path = imitate(imitate_cfg(tmp_path, name="bc3", policy={**SMALL_NET, "frame_stack": 3}))
    log = json.loads(path.with_name("imitation_log.json").read_text())
    assert log[0]["val_error"] < 0.5 * log[0]["untrained_val_error"]
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    policy = SB3Policy.load(path, env)
    assert policy.frame_stack == 3 and policy.model.observation_space["depth"].shape == (3, 48, 64)
    obs, _ = env.reset(seed=1_000_000)
    action, stack = policy.predict(obs, None, np.array([True]))
    assert action.shape == (4,) and stack.stack.depth.shape == (1, 3, 48, 64)
    assert not stack.stack.depth[0, :2].any() and np.array_equal(
        stack.stack.depth[0, 2], obs["depth"][0]
    )  # zeros before
    obs2, *_ = env.step(action)
    _, stack = policy.predict(obs2, stack, np.array([False]))
    assert np.array_equal(stack.stack.depth[0, 1], obs["depth"][0]) and np.array_equal(
        stack.stack.depth[0, 2], obs2["depth"][0]
    )
    _, stack = policy.predict(obs, stack, np.array([True]))  # a new episode clears the stack
    assert not stack.stack.depth[0, :2].any()
    assert evaluation.evaluate(str(path), EnvSpec(**HALL_ENV), [1_000_000])[0].steps > 0
    env.close()
    with pytest.raises(ConfigError, match="frame_stack"):
        train(train_cfg(tmp_path, name="ppo3", policy={**SMALL_NET, "frame_stack": 3}))


def test_ensemble_acts_with_its_members_mean_and_sums_their_training(tmp_path: Path) -> None:
    from falter_gym.agents.compare import training_info
    from falter_gym.agents.policies import EnsemblePolicy, load_policy

    small = {"total_timesteps": 64, "checkpoint_freq": 0, "ppo": {"n_steps": 32, "batch_size": 32}}
    paths = [str(train(train_cfg(tmp_path, name=f"m{k}", seed=k, **small))) for k in range(2)]
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    ensemble = load_policy("ensemble:" + ",".join(paths), env)
    assert isinstance(ensemble, EnsemblePolicy) and len(ensemble.members) == 2
    obs, _ = env.reset(seed=1_000_000)
    batch = {k: np.stack([v, v]) for k, v in obs.items()}
    members = [SB3Policy.load(p, env).predict(batch)[0] for p in paths]
    assert not np.allclose(members[0], members[1])  # two seeds: two different policies
    action, state = ensemble.predict(batch)
    np.testing.assert_allclose(action, (members[0] + members[1]) / 2, rtol=1e-6)
    assert action.dtype == np.float32 and isinstance(state, tuple) and len(state) == 2
    info = training_info("ensemble:" + ",".join(paths))
    walls = [json.loads((Path(p).parent / "train_summary.json").read_text())["wall_time_s"] for p in paths]
    assert info is not None and info["wall_time_s"] == pytest.approx(sum(walls))
    assert info["note"].endswith("(2 distinct runs)")
    kept = Path(paths[0]).parent / "rounds" / "round0.zip"  # a kept DAgger round of run m0: one run, counted once
    kept.parent.mkdir()
    shutil.copyfile(paths[0], kept)
    info = training_info(f"ensemble:{paths[0]},{kept}")
    assert (
        info is not None
        and info["wall_time_s"] == pytest.approx(walls[0])
        and info["note"].endswith("(1 distinct run)")
    )
    with pytest.raises(ModelFileError, match="at least 2 model paths"):
        load_policy(f"ensemble:{paths[0]}", env)
    with pytest.raises(ModelFileError, match="does not exist"):
        load_policy(f"ensemble:{paths[0]},{tmp_path / 'missing.zip'}", env)
    env.close()


def test_small_cnn_keeps_a_finer_grid_and_its_models_save_load_and_predict(tmp_path: Path) -> None:
    """policy.cnn=small: 5x7 cells on the 48x64 depth frame (NatureCNN: 2x4), 5x5 on a 48x48 map; the
    model is SB3's with falter's extractor, reloads with identical actions, and a bad kind is named."""
    import torch as th
    from gymnasium import spaces

    from falter_gym.agents.networks import DictExtractor, SmallImageCNN

    def grid(space: spaces.Box) -> tuple[int, ...]:  # the last convolution's output (before flattening)
        return tuple(SmallImageCNN(space, 8).cnn[:-1](th.zeros(1, *space.shape)).shape)

    depth = spaces.Box(0, 255, (1, 48, 64), np.uint8)
    assert grid(depth) == (1, 32, 5, 7)
    assert grid(spaces.Box(0, 255, (3, 48, 48), np.uint8))[2:] == (5, 5)
    both = spaces.Dict({"depth": depth, "state": spaces.Box(-1, 1, (5,), np.float32)})
    assert DictExtractor(both, cnn_output_dim=12).features_dim == 12 + 5
    with pytest.raises(ValueError, match="policy.cnn 'resnet': allowed values: nature, small"):
        DictExtractor(both, cnn="resnet")
    with pytest.raises(ConfigError, match="cnn"):
        train_cfg(tmp_path, policy={**SMALL_NET, "cnn": "resnet"})

    path = train(train_cfg(tmp_path, name="small", total_timesteps=64, checkpoint_freq=0,
                           policy={**SMALL_NET, "cnn": "small"}, ppo={"n_steps": 32, "batch_size": 32}))  # fmt: skip
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    policy = SB3Policy.load(path, env)
    extractor = policy.model.policy.features_extractor
    assert isinstance(extractor, DictExtractor) and isinstance(extractor.extractors["depth"], SmallImageCNN)
    obs, _ = env.reset(seed=1_000_000)
    again = SB3Policy.load(path, env)
    np.testing.assert_array_equal(policy.predict(obs)[0], again.predict(obs)[0])
    env.close()


def test_channels_last_fitting_matches_the_contiguous_one_and_saves_contiguous_weights(tmp_path: Path) -> None:
    """BC with the conv weights channels-last (the default) follows the contiguous fit's losses to float
    rounding on the same data and seed, repeats exactly, and saves its weights contiguous again."""
    import torch

    first = imitate(imitate_cfg(tmp_path, name="cl", epochs=3))
    dataset = str(first.with_name("dataset.npz"))
    flat = imitate(imitate_cfg(tmp_path, name="contiguous", epochs=3, dataset=dataset, channels_last=False))
    again = imitate(imitate_cfg(tmp_path, name="cl2", epochs=3, dataset=dataset))
    losses = [json.loads(p.with_name("imitation_log.json").read_text())[0]["loss"] for p in (first, flat, again)]
    assert losses[0] == losses[2]  # deterministic
    np.testing.assert_allclose(losses[0], losses[1], rtol=1e-4)
    with zipfile.ZipFile(first) as zf, zf.open("policy.pth") as fh:  # the weights as saved
        weights = torch.load(fh, map_location="cpu", weights_only=True)
    convs = [w for w in weights.values() if w.ndim == 4]
    assert convs and all(w.is_contiguous() for w in convs)


def test_dagger_selects_the_model_whose_own_rollouts_succeeded_most(tmp_path: Path) -> None:
    """select_rollouts: every round's learner is kept; model.zip is, of those that flew (nearly) alone
    (beta <= select_max_beta) and the final one (which flies select_rollouts more worlds), the one with the
    highest rollout success, the later on a tie; its files are copied as they were written."""
    base = imitate(imitate_cfg(tmp_path, epochs=3))
    cfg = imitate_cfg(tmp_path, name="sel", method="dagger", dataset=str(base.with_name("dataset.npz")), rounds=3,
                      episodes_per_round=2, epochs=2, round_epochs=1, beta0=0.5, beta_decay=0.0,
                      select_rollouts=2)  # fmt: skip
    path = imitate(cfg)
    log = json.loads(path.with_name("imitation_log.json").read_text())
    assert [r["beta"] for r in log[1:]] == [0.5, 0.0, 0.0]  # round 1 (model 0) flew half with the expert
    selection = json.loads(path.with_name("selection.json").read_text())
    own = {str(r["round"] - 1): np.mean([e["success"] for e in r["episodes"]]) for r in log[2:]}
    own["3"] = np.mean([e["success"] for e in selection["final_rollouts"]])
    assert len(selection["final_rollouts"]) == 2 and selection["success"] == pytest.approx(own)
    best = max(own.values())
    assert selection["selected"] == max(int(m) for m, s in own.items() if s == best)
    kept = path.parent / "rounds"
    assert sorted(p.name for p in kept.glob("round?.zip")) == [f"round{m}.zip" for m in range(4)]
    chosen = kept / f"round{selection['selected']}.zip"
    assert path.read_bytes() == chosen.read_bytes()
    assert vecnormalize_path(path).read_bytes() == vecnormalize_path(chosen).read_bytes()
    assert json.loads(path.with_name("train_summary.json").read_text())["selected_round"] == selection["selected"]
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    action, _ = SB3Policy.load(path, env).predict(env.reset(seed=0)[0])
    assert action.shape == (4,)
    env.close()
    with pytest.raises(ValueError, match="select_rollouts"):
        imitate_cfg(tmp_path, select_rollouts=5)  # method bc


def test_weight_average_is_the_moving_average_of_the_steps_and_leaves_the_fit_alone(tmp_path: Path) -> None:
    """ema_decay: the average after weights w1, w2 at decay 0.5 is w1 / 2 + w2 / 2 (hand-computed);
    inside averaged_weights the policy holds it, after it its own weights again. In a run the fitting
    follows the same losses as without averaging, while the saved model (and the logged held-out error)
    is the average's."""
    import torch

    from falter_gym.agents.config import IMITATION_VALIDATION_OFFSET
    from falter_gym.agents.evaluation import split_seeds
    from falter_gym.agents.imitate import action_error, averaged_weights, collect_parallel, weight_average

    net = torch.nn.Linear(2, 1)
    assert weight_average(net, 0.0) is None
    average = weight_average(net, 0.5)
    with torch.no_grad():
        net.weight.fill_(-1.0)  # changed after the average was made, which was never updated
    with averaged_weights(net, average):  # never updated: the net's own weights
        assert torch.equal(net.weight, torch.full((1, 2), -1.0))
    for value in (1.0, 3.0):
        with torch.no_grad():
            net.weight.fill_(value)
        average.update_parameters(net)
    with averaged_weights(net, average):
        assert torch.allclose(net.weight, torch.full((1, 2), 2.0))
    assert torch.equal(net.weight, torch.full((1, 2), 3.0))

    plain = imitate(imitate_cfg(tmp_path, name="plain", epochs=3, select_best_epoch=False))
    dataset = str(plain.with_name("dataset.npz"))
    averaged = imitate(imitate_cfg(tmp_path, name="ema", epochs=3, select_best_epoch=False, dataset=dataset,
                                   ema_decay=0.9))  # fmt: skip
    logs = [json.loads(p.with_name("imitation_log.json").read_text())[0] for p in (plain, averaged)]
    assert logs[0]["loss"] == logs[1]["loss"]  # the same fit
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    loaded = [SB3Policy.load(p, env) for p in (plain, averaged)]
    weights = [np.concatenate([w.detach().numpy().ravel() for w in m.model.policy.parameters()]) for m in loaded]
    assert not np.allclose(weights[0], weights[1])
    cfg = imitate_cfg(tmp_path)  # the logged held-out error is the saved weights' (its episodes collected again)
    seeds = split_seeds("test", cfg.validation_episodes, IMITATION_VALIDATION_OFFSET)
    validation, _ = collect_parallel(cfg, seeds, 1.0, None, 1)
    assert logs[1]["val_error"] != logs[0]["val_error"]
    for log, model in zip(logs, loaded):
        assert log["val_error"] == pytest.approx(action_error(model.model, model.normalizer, validation), abs=0)
    env.close()
    with pytest.raises(ConfigError, match="ema_decay"):
        imitate_cfg(tmp_path, ema_decay=1.0)


def test_laplace_likelihood_is_hand_computed_and_fits_the_median_where_the_gaussian_fits_the_mean(
    tmp_path: Path,
) -> None:
    """loss laplace: log-density -sum(|a - m| / s + log(2 s)) of the policy's mean m and std s (hand-computed);
    fitted on one observation followed by forward 1.0 in 70 % of the samples and -1.0 in 30 %, the
    Gaussian's mean goes to their mean (0.4), the Laplace's to their median (1.0, the more frequent mode)."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from falter_gym.agents.imitate import action_likelihood, bc_step, fit_optimizer, train_config_of
    from falter_gym.agents.train import build_model

    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    obs, _ = env.reset(seed=3)
    env.close()
    actions = torch.zeros((20, 4))
    actions[:14, 0], actions[14:, 0] = 1.0, -1.0
    means = {}
    for loss in ("gaussian", "laplace"):
        torch.manual_seed(0)
        cfg = imitate_cfg(tmp_path, loss=loss, learning_rate=1e-2, weight_decay=0.0)
        model = build_model(train_config_of(cfg), DummyVecEnv([lambda: evaluation.make_env(EnvSpec(**HALL_ENV))]))
        policy = model.policy
        batch = {k: torch.as_tensor(np.repeat(v[None], len(actions), 0)) for k, v in obs.items()}
        if loss == "laplace":  # the hand-computed density, at the untrained weights
            dist = policy.get_distribution(batch).distribution
            m, s = dist.mean.detach(), dist.stddev.detach()
            want = -(torch.abs(actions - m) / s + torch.log(2 * s)).sum(-1)
            got = action_likelihood(policy.get_distribution(batch), "laplace").log_prob(actions).detach()
            torch.testing.assert_close(got, want)
        optimizer = fit_optimizer(policy, cfg)
        for _ in range(400):
            bc_step(policy, optimizer, batch, actions, 0.0, loss)
        with torch.no_grad():
            means[loss] = float(policy.get_distribution(batch).distribution.mean[0, 0])
    assert means["gaussian"] == pytest.approx(0.4, abs=0.05)
    assert means["laplace"] == pytest.approx(1.0, abs=0.05)
    with pytest.raises(ValueError, match="allowed values: gaussian, laplace, expectile"):
        action_likelihood(None, "l1")
    with pytest.raises(ConfigError, match="action_bins"):
        imitate_cfg(tmp_path, loss="laplace", policy={**SMALL_NET, "action_bins": 5})
    with pytest.raises(ConfigError, match="loss"):
        imitate_cfg(tmp_path, loss="l1")


def test_forward_expectile_is_the_gaussian_at_one_half_and_fits_the_expectile(tmp_path: Path) -> None:
    """loss expectile: at forward_expectile 0.5 the Gaussian's own log-density; at 0.25, fitted on forward 1.0
    in 70 % of the samples and -1.0 in 30 %, the forward mean m solves 0.7 x 0.5 (1 - m) = 0.3 x 1.5 (m + 1)
    (the weights 2 tau above it, 2 (1 - tau) below): m = -0.125 (the Gaussian's: 0.4); the other actions,
    all 0.3, still fit their mean."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from falter_gym.agents.imitate import action_likelihood, bc_step, fit_optimizer, train_config_of
    from falter_gym.agents.train import build_model

    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    obs, _ = env.reset(seed=3)
    env.close()
    actions = torch.full((20, 4), 0.3)
    actions[:14, 0], actions[14:, 0] = 1.0, -1.0
    torch.manual_seed(0)
    cfg = imitate_cfg(tmp_path, loss="expectile", forward_expectile=0.25, learning_rate=1e-2, weight_decay=0.0)
    model = build_model(train_config_of(cfg), DummyVecEnv([lambda: evaluation.make_env(EnvSpec(**HALL_ENV))]))
    policy = model.policy
    batch = {k: torch.as_tensor(np.repeat(v[None], len(actions), 0)) for k, v in obs.items()}
    dist = policy.get_distribution(batch)
    half = action_likelihood(dist, "expectile", 0.5).log_prob(actions).detach()
    torch.testing.assert_close(half, dist.log_prob(actions).detach())
    optimizer = fit_optimizer(policy, cfg)
    for _ in range(400):
        bc_step(policy, optimizer, batch, actions, 0.0, "expectile", expectile=cfg.forward_expectile)
    with torch.no_grad():
        mean = policy.get_distribution(batch).distribution.mean[0]
    assert float(mean[0]) == pytest.approx(-0.125, abs=0.05)
    assert mean[1:].tolist() == pytest.approx([0.3, 0.3, 0.3], abs=0.05)
    with pytest.raises(ConfigError, match="forward_expectile"):
        imitate_cfg(tmp_path, loss="expectile", forward_expectile=1.0)
    with pytest.raises(ConfigError, match="action_bins"):
        imitate_cfg(tmp_path, loss="expectile", policy={**SMALL_NET, "action_bins": 5})


def test_mode_head_fits_the_mode_frequencies_and_adds_its_weighted_cross_entropy(tmp_path: Path) -> None:
    """mode_weight: on 20 copies of one observation labelled with mode 2 in 14 and mode 5 in 6, the head's
    softmax fits the frequencies (0.7, 0.3: cross-entropy's minimiser); the first step's loss is the plain
    BC loss + mode_weight x the cross-entropy computed by hand from the head's logits, and the gradient
    reaches the policy's actor."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from falter_gym.agents.imitate import ModeHead, actor_latent, bc_step, fit_optimizer, train_config_of
    from falter_gym.agents.train import build_model
    from falter_gym.baselines.expert import PLAN_MODES

    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    obs, _ = env.reset(seed=3)
    env.close()
    torch.manual_seed(0)
    cfg = imitate_cfg(tmp_path, mode_weight=0.5, learning_rate=1e-2, weight_decay=0.0)
    model = build_model(train_config_of(cfg), DummyVecEnv([lambda: evaluation.make_env(EnvSpec(**HALL_ENV))]))
    policy = model.policy
    head = ModeHead(policy, len(PLAN_MODES))
    batch = {k: torch.as_tensor(np.repeat(v[None], 20, 0)) for k, v in obs.items()}
    actions = torch.full((20, 4), 0.3)
    modes = torch.tensor([2] * 14 + [5] * 6)
    with torch.no_grad():
        logits = head(actor_latent(policy, batch))[0]
        dist = policy.get_distribution(batch)
        plain = float(-dist.log_prob(actions).mean())
    log_softmax = logits - torch.logsumexp(logits, 0)
    by_hand = -(14 * float(log_softmax[2]) + 6 * float(log_softmax[5])) / 20
    optimizer = fit_optimizer(policy, cfg, head)
    before = [p.detach().clone() for p in policy.mlp_extractor.policy_net.parameters()]
    first = bc_step(policy, optimizer, batch, actions, 0.0, mode_aux=(head, modes, cfg.mode_weight))
    assert first == pytest.approx(plain + 0.5 * by_hand, rel=1e-5)
    assert any(not torch.equal(b, p) for b, p in zip(before, policy.mlp_extractor.policy_net.parameters()))
    for _ in range(300):
        bc_step(policy, optimizer, batch, actions, 0.0, mode_aux=(head, modes, cfg.mode_weight))
    with torch.no_grad():
        p = torch.softmax(head(actor_latent(policy, batch))[0], 0)
    assert float(p[2]) == pytest.approx(0.7, abs=0.03) and float(p[5]) == pytest.approx(0.3, abs=0.03)
    with pytest.raises(ConfigError, match="mode_weight"):
        imitate_cfg(tmp_path, mode_weight=1.0, policy={**SMALL_NET, "lstm_hidden": 8})


def test_mode_weighted_run_records_the_expert_modes_it_flew(tmp_path: Path) -> None:
    """A BC run with mode_weight > 0 records each step's expert mode: the modes of the expert flying the run's
    first training world alone (``trace_episode``), step for step; it logs the head's held-out accuracy; a
    dataset= without modes is refused, naming mode_weight."""
    from falter_gym.agents.config import SPLIT_FIRST_SEED
    from falter_gym.agents.envs import make_env
    from falter_gym.baselines import FalterExpert
    from falter_gym.baselines.expert import PLAN_MODES
    from falter_gym.baselines.trace import trace_episode

    path = imitate(imitate_cfg(tmp_path, mode_weight=1.0, epochs=3))
    data = Dataset.load(path.with_name("dataset.npz"))
    assert data.mode is not None and data.mode.dtype == np.int8 and len(data.mode) == len(data)
    first = SPLIT_FIRST_SEED["train"]
    flown = data.mode[data.episode == first]
    env = make_env(EnvSpec(**HALL_ENV))
    steps, _ = trace_episode(env, FalterExpert.from_env(env, "default"), first)
    env.close()
    assert [PLAN_MODES[m] for m in flown] == [s.mode for s in steps[: len(flown)]]
    log = json.loads(path.with_name("imitation_log.json").read_text())
    assert 0.0 <= log[0]["val_mode_accuracy"] <= 1.0
    plain = imitate(imitate_cfg(tmp_path, name="plain", epochs=1))
    assert Dataset.load(plain.with_name("dataset.npz")).mode is None
    with pytest.raises(ValueError, match="mode_weight"):
        imitate(imitate_cfg(tmp_path, name="refused", mode_weight=1.0, dataset=str(plain.with_name("dataset.npz"))))


def test_laplace_run_selects_epochs_by_the_absolute_error_and_logs_both_errors(tmp_path: Path) -> None:
    """A BC run with loss laplace: its epochs' held-out errors are absolute errors (the kept epoch the lowest of
    them), and its log holds the saved model's squared and absolute errors, as action_error computes them."""
    from falter_gym.agents.config import IMITATION_VALIDATION_OFFSET
    from falter_gym.agents.evaluation import split_seeds
    from falter_gym.agents.imitate import action_error, collect_parallel

    path = imitate(imitate_cfg(tmp_path, name="lap", loss="laplace", epochs=4))
    log = json.loads(path.with_name("imitation_log.json").read_text())[0]
    cfg = imitate_cfg(tmp_path)
    validation, _ = collect_parallel(
        cfg, split_seeds("test", cfg.validation_episodes, IMITATION_VALIDATION_OFFSET), 1.0, None, 1
    )
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    model = SB3Policy.load(path, env)
    env.close()
    squared = action_error(model.model, model.normalizer, validation)
    absolute = action_error(model.model, model.normalizer, validation, absolute=True)
    assert log["val_error"] == pytest.approx(squared, abs=0)
    assert log["val_abs_error"] == pytest.approx(absolute, abs=0)
    # (The epochs' errors come from the channels-last weights the fit runs on; the saved model is contiguous,
    # and some CPUs' conv kernels of the two layouts differ in the last float32 bits.)
    assert absolute == pytest.approx(min(log["epoch_val_error"]), rel=1e-6) and squared != absolute


def test_takeover_is_due_when_the_guard_cylinder_comes_within_the_clearance_now_or_ahead() -> None:
    """A wall whose face is 1 m ahead of the copter's centre: a gap of 1 - 0.38 = 0.62 m now; at 1.2 m/s,
    0.5 s ahead, 0.02 m (within 0.05 m); flying away or looking 0 s ahead, none."""
    from types import SimpleNamespace

    from falter_gym.agents.imitate import Takeover
    from falter_gym.envs.primitives import Kind, Primitives
    from falter_gym.envs.vehicle import VehicleConfig

    prims = Primitives()
    prims.add_box((2.0, 0.0, 1.5), (1.0, 3.0, 1.5), Kind.WALL)
    base = SimpleNamespace(world=SimpleNamespace(primitives=prims), vehicle=VehicleConfig())
    env = SimpleNamespace(unwrapped=base)
    take = Takeover(clearance=0.05, lookahead=0.5, steps=15)
    at = {"position": [0.0, 0.0, 1.5]}
    assert not take.due(env, {**at, "velocity": [0.0, 0.0, 0.0]})
    assert take.due(env, {**at, "velocity": [1.2, 0.0, 0.0]})
    assert not take.due(env, {**at, "velocity": [-1.2, 0.0, 0.0]})
    assert not Takeover(0.05, 0.0, 15).due(env, {**at, "velocity": [1.2, 0.0, 0.0]})
    assert Takeover(0.7, 0.0, 15).due(env, {**at, "velocity": [0.0, 0.0, 0.0]})


class _FlySideways:
    """A stand-in learner that flies to its left at full speed, into the hall's side wall."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):  # noqa: ANN001, ANN201
        return np.array([0.0, 1.0, 0.0, 0.0], np.float32), None


def test_with_takeover_the_expert_saves_a_learner_flying_into_a_wall(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a takeover the sideways flier collides with the hall's wall within the episode; with one the
    expert takes the controls before each contact, the episode goes on without a collision (every step
    labelled), and it counts as no success however it ends."""
    from falter_gym.agents import imitate as imitate_module
    from falter_gym.agents.imitate import Takeover, collect

    monkeypatch.setattr(imitate_module.SB3Policy, "load", staticmethod(lambda path, env: _FlySideways()))
    spec = EnvSpec(**HALL_ENV)
    _, plain_stats = collect(spec, "default", "stub.zip", 0.0, 150, 0, 0, False, None, None, False, [0])
    assert plain_stats[0]["collision"] == 1.0 and plain_stats[0]["steps"] < 60
    assert "takeovers" not in plain_stats[0]
    taken, stats = collect(
        spec, "default", "stub.zip", 0.0, 150, 0, 0, False, Takeover(0.05, 0.5, 15), None, False, [0]
    )
    assert stats[0]["collision"] == 0.0 and stats[0]["takeovers"] >= 2
    assert stats[0]["success"] == 0.0 and len(taken) == stats[0]["steps"] > plain_stats[0]["steps"]


def test_clearance_weights_are_hand_computed() -> None:
    """1 + weight * clip(1 - gap / band, 0, 1): band 0.25 m, weight 4."""
    from falter_gym.agents.imitate import clearance_weights

    got = clearance_weights(np.array([0.5, 0.25, 0.125, 0.0, -0.1]), 4.0, 0.25)
    np.testing.assert_allclose(got, [1.0, 1.0, 3.0, 5.0, 5.0])


def test_guard_gap_is_the_least_of_now_and_ahead() -> None:
    """The wall of the takeover test (face 1 m ahead, guard radius 0.38 m): 0.62 m now; 0.5 s ahead at
    1.2 m/s, 0.02 m; flying away, still 0.62 m (now is the nearer)."""
    from types import SimpleNamespace

    from falter_gym.agents.imitate import guard_gap
    from falter_gym.envs.primitives import Kind, Primitives
    from falter_gym.envs.vehicle import VehicleConfig

    prims = Primitives()
    prims.add_box((2.0, 0.0, 1.5), (1.0, 3.0, 1.5), Kind.WALL)
    env = SimpleNamespace(unwrapped=SimpleNamespace(world=SimpleNamespace(primitives=prims), vehicle=VehicleConfig()))
    at = {"position": [0.0, 0.0, 1.5]}
    assert guard_gap(env, {**at, "velocity": [0.0, 0.0, 0.0]}, 0.5) == pytest.approx(0.62)
    assert guard_gap(env, {**at, "velocity": [1.2, 0.0, 0.0]}, 0.5) == pytest.approx(0.02)
    assert guard_gap(env, {**at, "velocity": [-1.2, 0.0, 0.0]}, 0.5) == pytest.approx(0.62)


def test_clearance_weighted_bc_fits_the_weighted_mean_and_its_loss_is_hand_computed(tmp_path: Path) -> None:
    """One observation followed by forward 1.0 in 14 samples (weight 1) and -1.0 in 6 (weight 5, at contact):
    the weighted NLL at the untrained weights is sum(w * -log p) / sum(w) (hand-computed from the policy's
    Gaussian), and the fitted mean goes to the weighted mean (14 - 30) / (14 + 30) = -0.364, not the plain 0.4."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from falter_gym.agents.imitate import bc_step, clearance_weights, fit_optimizer, train_config_of
    from falter_gym.agents.train import build_model

    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    obs, _ = env.reset(seed=3)
    env.close()
    actions = torch.zeros((20, 4))
    actions[:14, 0], actions[14:, 0] = 1.0, -1.0
    gaps = np.r_[np.full(14, 0.6), np.zeros(6)]
    weights = torch.as_tensor(clearance_weights(gaps, 4.0, 0.25), dtype=torch.float32)
    torch.manual_seed(0)
    cfg = imitate_cfg(tmp_path, learning_rate=1e-2, weight_decay=0.0)
    model = build_model(train_config_of(cfg), DummyVecEnv([lambda: evaluation.make_env(EnvSpec(**HALL_ENV))]))
    policy = model.policy
    batch = {k: torch.as_tensor(np.repeat(v[None], len(actions), 0)) for k, v in obs.items()}
    with torch.no_grad():
        nll = -policy.get_distribution(batch).log_prob(actions)
    want = float((weights * nll).sum() / weights.sum())
    optimizer = fit_optimizer(policy, cfg)
    assert bc_step(policy, optimizer, batch, actions, 0.0, weights=weights) == pytest.approx(want, rel=1e-5)
    assert want != pytest.approx(float(nll.mean()), rel=1e-3)
    for _ in range(400):
        bc_step(policy, optimizer, batch, actions, 0.0, weights=weights)
    with torch.no_grad():
        mean = float(policy.get_distribution(batch).distribution.mean[0, 0])
    assert mean == pytest.approx(-16.0 / 44.0, abs=0.05)


def test_collections_record_the_gap_that_closes_before_a_collision_and_weighting_needs_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With a gap look-ahead every collected step records its guard_gap: the sideways flier's gap falls
    from the hall's open floor to within 0.05 m of its wall before the collision; a clearance-weighted fit
    of a dataset without gaps is refused, naming clearance_weight."""
    from falter_gym.agents import imitate as imitate_module
    from falter_gym.agents.imitate import Dataset, bc_fit, collect, imitation_model

    monkeypatch.setattr(imitate_module.SB3Policy, "load", staticmethod(lambda path, env: _FlySideways()))
    data, stats = collect(EnvSpec(**HALL_ENV), "default", "stub.zip", 0.0, 150, 0, 0, False, None, 0.5, False, [0])
    assert stats[0]["collision"] == 1.0 and data.gap is not None and len(data.gap) == len(data) == stats[0]["steps"]
    assert data.gap[0] > 0.3 and data.gap[-1] < 0.05 and data.gap.min() == data.gap[-3:].min()
    path = tmp_path / "d.npz"
    data.save(path)
    np.testing.assert_array_equal(Dataset.load(path).gap, data.gap)
    cfg = imitate_cfg(tmp_path, clearance_weight=4.0)
    model, norm = imitation_model(cfg)
    plain = Dataset(data.depth, data.state, data.action, data.episode)
    with pytest.raises(ValueError, match="clearance_weight 4.0 needs the dataset's gap"):
        bc_fit(model, norm, plain, cfg, np.random.default_rng(0), epochs=1)
    losses, _ = bc_fit(model, norm, data, cfg, np.random.default_rng(0), epochs=1)
    assert np.isfinite(losses).all()


def _anchor_dataset(path: Path, n: int, rng: np.random.Generator, with_map: bool = False) -> Path:
    """``n`` random observations of the hall's spaces, every one labelled with the same expert action."""
    data = Dataset(
        depth=rng.integers(0, 256, size=(n, 1, 48, 64), dtype=np.uint8),
        state=rng.normal(size=(n, 15)).astype(np.float32),
        action=np.tile(np.array([0.5, -0.5, 0.25, 0.0], np.float32), (n, 1)),
        episode=np.zeros(n, np.int64),
        map=rng.integers(0, 256, size=(n, 3, 48, 48), dtype=np.uint8) if with_map else None,
    )
    data.save(path)
    return path


def test_anchor_forward_expectile_error_is_hand_computed() -> None:
    """Means 0 against targets forward +1 and -1 (other actions 0.5 off): squared errors 1, 1 forward and
    0.25 elsewhere. At tau 0.5 the plain mean squared error (1 x 2 + 0.25 x 6) / 8; at 0.25 the forward
    target above the mean weighs 0.5, the one below 1.5: (0.5 + 1.5 + 1.5) / 8."""
    import torch

    from falter_gym.agents.anchor import forward_expectile_error

    mean = torch.zeros((2, 4))
    target = torch.tensor([[1.0, 0.5, 0.5, 0.5], [-1.0, -0.5, 0.5, -0.5]])
    assert float(forward_expectile_error(mean, target, 0.5)) == pytest.approx(3.5 / 8)
    assert float(forward_expectile_error(mean, target, 0.5)) == float(((mean - target) ** 2).mean())
    assert float(forward_expectile_error(mean, target, 0.25)) == pytest.approx(3.5 / 8)
    assert float(forward_expectile_error(mean, target[:1], 0.25)) == pytest.approx((0.5 + 0.75) / 4)
    assert float(forward_expectile_error(mean, target[1:], 0.25)) == pytest.approx((1.5 + 0.75) / 4)


def test_expert_anchor_pulls_the_actor_toward_the_dataset_actions_and_checks_its_input(tmp_path: Path) -> None:
    """With PPO's own learning rate 0, only the anchor moves the actor: its mean action on the dataset's
    observations ends far nearer the expert's than the same seed's untouched policy, and the loss it logs
    falls. A dataset without the memory image a memory-map policy reads, and the anchor off PPO, are refused."""
    import csv

    path = _anchor_dataset(tmp_path / "d.npz", 64, np.random.default_rng(0))
    data = Dataset.load(path)
    errors = {}
    for anchored in (False, True):
        anchor = {"dataset": str(path), "steps": 10, "batch_size": 32, "learning_rate": 3e-3} if anchored else {}
        cfg = train_cfg(
            tmp_path, name=f"a{anchored}", total_timesteps=384, checkpoint_freq=0,
            ppo={"n_steps": 64, "batch_size": 64, "n_epochs": 1, "learning_rate": 0.0}, anchor=anchor,
        )  # fmt: skip
        policy = SB3Policy.load(train(cfg))
        acts = np.stack([policy.predict({"depth": d, "state": s})[0] for d, s in zip(data.depth, data.state)])
        errors[anchored] = float(((acts - data.action) ** 2).mean())
    assert errors[True] < 0.25 * errors[False]
    with open(tmp_path / "aTrue" / "progress.csv") as f:
        log = [float(row["anchor/loss"]) for row in csv.DictReader(f) if row.get("anchor/loss")]
    assert len(log) == 2 and log[1] < log[0]  # two updates were followed by a rollout: two anchor rounds
    cfg = train_cfg(
        tmp_path, name="frozen", total_timesteps=384, checkpoint_freq=0, critic_warmup_steps=128,
        ppo={"n_steps": 64, "batch_size": 64, "n_epochs": 1}, anchor={"dataset": str(path), "steps": 2},
    )  # fmt: skip
    train(cfg)
    with open(tmp_path / "frozen" / "progress.csv") as f:
        rows = [row for row in csv.DictReader(f) if row.get("anchor/loss")]
    assert len(rows) == 1  # the update at 128 steps had the actor frozen: only the one at 256 is anchored
    cfg = train_cfg(tmp_path, name="m", anchor={"dataset": str(path)}, policy={**SMALL_NET, "memory_map": 48})
    with pytest.raises(ValueError, match="anchor.dataset"):
        train(cfg)
    with pytest.raises(ConfigError, match="anchor.dataset"):
        train_cfg(tmp_path, algo="sac", anchor={"dataset": str(path)})


def test_anchor_mode_weight_fits_the_dataset_modes_and_saves_its_classifier(tmp_path: Path) -> None:
    """anchor.mode_weight: on a dataset whose expert mode is the sign of the first state feature (climb where
    it is positive, map elsewhere), the anchor's logged mode cross-entropy falls below its start, and each
    checkpoint's anchor state holds the classifier. A dataset without modes, and the online expert beside
    mode_weight, are refused naming the field."""
    import csv

    import torch as th

    from falter_gym.baselines.expert import PLAN_MODES

    plain = _anchor_dataset(tmp_path / "plain.npz", 64, np.random.default_rng(0))
    data = Dataset.load(plain)
    data.mode = np.where(data.state[:, 0] > 0, PLAN_MODES.index("climb"), PLAN_MODES.index("map")).astype(np.int8)
    data.save(tmp_path / "modes.npz")
    anchor = {"dataset": str(tmp_path / "modes.npz"), "steps": 10, "batch_size": 32, "learning_rate": 3e-3}
    cfg = train_cfg(
        tmp_path, name="modes", total_timesteps=384, checkpoint_freq=384,
        ppo={"n_steps": 64, "batch_size": 64, "n_epochs": 1, "learning_rate": 0.0},
        anchor={**anchor, "mode_weight": 1.0},
    )  # fmt: skip
    run = train(cfg).parent
    with open(run / "progress.csv") as f:
        log = [float(row["anchor/mode_loss"]) for row in csv.DictReader(f) if row.get("anchor/mode_loss")]
    assert len(log) == 2 and log[1] < log[0]
    saved = th.load(run / "checkpoints" / "rl_model_anchor_384_steps.pt", weights_only=False)
    assert saved["head"]["linear.weight"].shape[0] == len(PLAN_MODES)
    cfg = train_cfg(tmp_path, name="none", anchor={"dataset": str(plain), "mode_weight": 1.0})
    with pytest.raises(ValueError, match="anchor.mode_weight"):
        train(cfg)
    with pytest.raises(ConfigError, match="anchor.mode_weight"):
        train_cfg(tmp_path, anchor={"dataset": str(plain), "mode_weight": 1.0, "online_expert": "teacher"})


def test_resume_continues_the_expert_anchor_from_its_checkpointed_state(tmp_path: Path) -> None:
    """Each checkpoint saves the anchor's Adam moments and sampling RNG beside the model, and ``--resume``
    restores them: the resumed run's anchor state counts the Adam steps and batch draws of both parts
    (a restarted anchor would count only its own). A checkpoint without the state warns and restarts."""
    import torch as th

    def adam_steps(saved: dict) -> int:
        return int(max(float(s["step"]) for s in saved["optimizer"]["state"].values()))

    data = _anchor_dataset(tmp_path / "d.npz", 64, np.random.default_rng(0))
    cfg = train_cfg(tmp_path, seed=3, anchor={"dataset": str(data), "steps": 3, "batch_size": 16})
    run = train(cfg).parent
    ckpts = run / "checkpoints"
    # Rollouts of 128 steps: the one anchor round (after the update at 128) precedes the checkpoint at 256.
    assert adam_steps(th.load(ckpts / "rl_model_anchor_256_steps.pt", weights_only=False)) == 3
    resumed = build(TrainConfig, {**load_yaml(run / "config.yaml"), "total_timesteps": 512})
    train(resumed, resume=True)  # from the checkpoint at 256: one more round, after the update at 384
    saved = th.load(ckpts / "rl_model_anchor_512_steps.pt", weights_only=False)
    assert adam_steps(saved) == 6
    rng = np.random.default_rng(3)
    for _ in range(6):  # the batches of both parts, drawn from one continued stream
        rng.integers(0, 64, size=16)
    assert saved["rng"] == rng.bit_generator.state
    (ckpts / "rl_model_anchor_512_steps.pt").unlink()
    with pytest.warns(UserWarning, match="no anchor state rl_model_anchor_512_steps.pt"):
        train(build(TrainConfig, {**load_yaml(run / "config.yaml"), "total_timesteps": 768}), resume=True)
    assert adam_steps(th.load(ckpts / "rl_model_anchor_768_steps.pt", weights_only=False)) == 3


class _SeedLog(gym.Env):
    """The least env a SplitSeeds wrapper needs: it records the seeds it is reset with."""

    observation_space = gym.spaces.Box(0.0, 1.0, (1,))
    action_space = gym.spaces.Box(0.0, 1.0, (1,))

    def __init__(self) -> None:
        self.seeds: list[int | None] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        self.seeds.append(seed)
        return np.zeros(1, np.float32), {}


def test_split_seeds_replay_a_reproducible_share_of_the_given_worlds() -> None:
    from falter_gym.agents.envs import SplitSeeds

    replay = (7, 70, 700)
    a, b = (SplitSeeds(_SeedLog(), "train", 5, stride=2, replay=replay, replay_fraction=0.3) for _ in range(2))
    plain = SplitSeeds(_SeedLog(), "train", 5, stride=2)
    seeds, sequence = [], []
    for k in range(2000):
        a.count = b.count = plain.count = k
        seeds.append(a.next_seed())
        assert b.next_seed() == seeds[-1]  # a pure function of (first, k): the same in every process
        sequence.append(plain.next_seed())
    replayed = [s != q for s, q in zip(seeds, sequence)]
    assert 0.26 < np.mean(replayed) < 0.34  # binomial(2000, 0.3): sd 0.010
    assert {s for s, r in zip(seeds, replayed) if r} == set(replay)
    assert all(s == 5 + 2 * k for k, (s, r) in enumerate(zip(seeds, replayed)) if not r)
    a.count = 0
    announced = [a.next_seed()]
    a.reset()
    announced.append(a.next_seed())
    a.reset()
    assert a.env.seeds == announced  # reset takes the seed next_seed announced (world preparation relies on it)
    with pytest.raises(ValueError, match=r"outside the test split \[1000000, 2000000\)"):
        SplitSeeds(_SeedLog(), "test", 0, replay=(7,), replay_fraction=0.5)


def test_replay_reads_the_failed_training_worlds_of_an_evaluation_and_training_flies_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from falter_gym.agents.config import ReplayParams
    from falter_gym.agents.envs import SplitSeeds, replay_seeds

    out = tmp_path / "train_eval.json"
    assert main(["evaluate", "--policy", "random", "--split", "train", "--episodes", "2", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["split"] == "train" and report["seeds"] == [0, 1]
    assert [e["seed"] for e in report["episodes"]] == [0, 1]
    assert report["summary"]["success"]["mean"] == np.mean([e["success"] for e in report["episodes"]])
    spec = EnvSpec(**HALL_ENV)
    report["episodes"][0]["success"] = True  # one success, one failure: only the failure is replayed
    report["episodes"][1]["success"] = False
    out.write_text(json.dumps(report))
    with pytest.warns(UserWarning, match="without this run's env.overrides"):  # (the hall is a map override)
        assert replay_seeds(ReplayParams(str(out)), spec) == (1,)

    used: list[int] = []
    real_reset = SplitSeeds.reset

    def spy(self, *, seed=None, options=None):  # type: ignore[no-untyped-def]
        if self.base == 0 and seed is None:
            used.append(self.next_seed())
        return real_reset(self, seed=seed, options=options)

    monkeypatch.setattr(SplitSeeds, "reset", spy)
    cfg = train_cfg(tmp_path, total_timesteps=128, checkpoint_freq=0, replay={"episodes": str(out), "fraction": 1.0})
    with pytest.warns(UserWarning, match="env.overrides"):
        run = train(cfg).parent
    assert used and set(used) == {1}  # every training reset replays the failed world
    assert json.loads((run / "train_summary.json").read_text())["replay_worlds"] == 1

    for change, match in (
        ({"split": "test"}, "episodes of the 'test' split; allowed: 'train'"),
        (
            {"env": {"id": "falter_gym/Corridor-v0", "config": "default"}},
            "allowed: this run's env.id falter_gym/Rooms-v0",
        ),
        ({"env": {"id": "falter_gym/Rooms-v0", "config": "other"}}, "and env.config default"),
        ({"episodes": [{"seed": 1, "success": True}]}, "nothing to replay"),
        ({"episodes": "nonsense"}, "not a falter evaluate --out file"),
    ):
        (tmp_path / "bad.json").write_text(json.dumps({**report, **change}))
        with pytest.raises(ConfigError, match=match), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            replay_seeds(ReplayParams(str(tmp_path / "bad.json")), spec)
    with pytest.raises(FileNotFoundError, match="replay.episodes"):
        replay_seeds(ReplayParams(str(tmp_path / "missing.json")), spec)
    with pytest.raises(ConfigError, match="replay.fraction"):
        train_cfg(tmp_path, replay={"episodes": str(out), "fraction": 1.5})
