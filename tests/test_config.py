"""Preset files: ``extends`` layering (falter_gym.config.load_preset)."""

from __future__ import annotations

import dataclasses

import pytest

from falter_gym.baselines.expert import load_expert_config
from falter_gym.config import ConfigError, load_preset
from falter_gym.envs.config import load_env_config


def write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def test_extends_merges_over_the_parent_chain(tmp_path):
    write(tmp_path / "base.yaml", "a: 1\nb: 2\nnest: {x: 1, y: 2}\n")
    write(tmp_path / "mid.yaml", "extends: base.yaml\nb: 3\nnest: {y: 5}\n")
    child = write(tmp_path / "child.yaml", "extends: mid.yaml\nc: 4\n")
    # Mappings merge key by key, everything else replaces; the nearest layer wins; `extends` is consumed.
    assert load_preset(child, "expert") == {"a": 1, "b": 3, "c": 4, "nest": {"x": 1, "y": 5}}


def test_extends_a_shipped_preset_by_name(tmp_path):
    child = write(tmp_path / "child.yaml", "extends: default\nheight_tolerance: 0.25\n")
    cfg, default = load_expert_config(str(child)), load_expert_config("default")
    assert cfg.height_tolerance == 0.25
    assert dataclasses.replace(cfg, height_tolerance=default.height_tolerance) == default


#: The default preset's keys added in session 39, which the DAgger teachers keep off (their models were
#: taught without them): the dataclass's own values, as the default was before.
S39_KEYS = {"unclear_bands_after", "retreat_heights_in_place"}
#: Session 40's keys that the default sets (the layered search, the speed-rise limit), off in every preset that
#: extends default_s38 or default_s39.
S40_KEYS = {"layered_bands", "layered_climb_cost", "map_speed_rise"}
#: Session 41's key that the default sets (the growth of the unobserved cells beside the map path), off in every
#: preset that extends default_s38, default_s39 or default_s40.
S41_KEYS = {"hidden_radius"}


def test_session39_keys_are_on_in_the_default_and_off_in_the_teachers():
    default = load_expert_config("default")
    assert default.unclear_bands_after == 20 and default.retreat_heights_in_place is True
    for name in ("default_s38", "teacher", "teacher_nominal", "teacher_smooth"):
        teacher = load_expert_config(name)
        assert teacher.unclear_bands_after is None and teacher.retreat_heights_in_place is False, name
    fields = {f.name: f.default for f in dataclasses.fields(default)}
    assert fields["unclear_bands_after"] is None and fields["retreat_heights_in_place"] is False


def test_session40_keys_are_on_in_the_default_and_off_before_it():
    default = load_expert_config("default")
    assert default.layered_bands is True and default.layered_climb_cost == 0.5 and default.map_speed_rise == 0.2
    fields = {f.name: f.default for f in dataclasses.fields(default)}
    assert fields["layered_bands"] is False and fields["layered_climb_cost"] == 1.0 and fields["map_speed_rise"] is None
    for name in ("default_s38", "default_s39", "teacher", "teacher_nominal", "teacher_smooth"):
        before = load_expert_config(name)
        assert before.layered_bands is False and before.layered_climb_cost == 1.0, name
        assert before.map_speed_rise is None, name
    s39 = load_expert_config("default_s39")
    changed = {f.name for f in dataclasses.fields(s39) if getattr(s39, f.name) != getattr(default, f.name)}
    assert changed == S40_KEYS | S41_KEYS


def test_session41_key_is_on_in_the_default_and_off_before_it():
    default = load_expert_config("default")
    assert default.hidden_radius == 0.5 and default.peek_frames == 15
    fields = {f.name: f.default for f in dataclasses.fields(default)}
    assert fields["hidden_radius"] is None
    for name in ("default_s38", "default_s39", "default_s40", "teacher", "teacher_nominal", "teacher_smooth"):
        assert load_expert_config(name).hidden_radius is None, name
    s40 = load_expert_config("default_s40")
    changed = {f.name for f in dataclasses.fields(s40) if getattr(s40, f.name) != getattr(default, f.name)}
    assert changed == S41_KEYS


def test_teacher_preset_is_default_with_a_wider_height_tolerance():
    teacher, default = load_expert_config("teacher"), load_expert_config("default")
    changed = {f.name for f in dataclasses.fields(teacher) if getattr(teacher, f.name) != getattr(default, f.name)}
    assert changed == {"height_tolerance"} | S39_KEYS | S40_KEYS | S41_KEYS
    assert teacher.height_tolerance == 0.3 > default.height_tolerance


def test_teacher_s41_preset_is_the_current_default_with_the_teachers_height_tolerance():
    teacher, default = load_expert_config("teacher_s41"), load_expert_config("default")
    changed = {f.name for f in dataclasses.fields(teacher) if getattr(teacher, f.name) != getattr(default, f.name)}
    assert changed == {"height_tolerance"}
    assert teacher.height_tolerance == load_expert_config("teacher").height_tolerance == 0.3
    assert teacher.hidden_radius == default.hidden_radius is not None  # session 41's key stays on


def test_teacher_nominal_preset_widens_the_tolerance_in_the_nominal_band_only():
    teacher, default = load_expert_config("teacher_nominal"), load_expert_config("default")
    changed = {f.name for f in dataclasses.fields(teacher) if getattr(teacher, f.name) != getattr(default, f.name)}
    assert (
        changed == {"nominal_height_tolerance"} | S39_KEYS | S40_KEYS | S41_KEYS
        and default.nominal_height_tolerance is None
    )
    assert teacher.nominal_height_tolerance == load_expert_config("teacher").height_tolerance == 0.3


def test_teacher_smooth_preset_is_teacher_nominal_with_a_height_slowdown():
    smooth, nominal = load_expert_config("teacher_smooth"), load_expert_config("teacher_nominal")
    assert load_expert_config("default").height_slowdown is None
    assert dataclasses.replace(smooth, height_slowdown=None) == nominal and smooth.height_slowdown == 0.3


def test_extends_cycle_names_the_chain(tmp_path):
    write(tmp_path / "a.yaml", "extends: b.yaml\nx: 1\n")
    write(tmp_path / "b.yaml", "extends: a.yaml\ny: 1\n")
    with pytest.raises(ConfigError, match=r"cycle: .*a\.yaml -> .*b\.yaml -> .*a\.yaml"):
        load_preset(tmp_path / "a.yaml", "expert")


def test_extends_bad_values_are_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="extends must be a preset name or a .yaml path, got 3"):
        load_preset(write(tmp_path / "n.yaml", "extends: 3\n"), "env")
    with pytest.raises(ConfigError, match="unknown env preset 'nope'; allowed values: .*default"):
        load_preset(write(tmp_path / "u.yaml", "extends: nope\n"), "env")
    with pytest.raises(ConfigError, match="does not exist"):
        load_preset(write(tmp_path / "m.yaml", "extends: missing.yaml\n"), "env")


def test_env_preset_extends_merges_nested_keys_and_keeps_validation(tmp_path):
    # `hard` differs from the dataclass defaults (the `default` env preset does not), so a lost parent shows.
    child = write(tmp_path / "env.yaml", "extends: hard\nrooms: {door_width: [1.4, 1.5]}\n")
    cfg, hard = load_env_config(str(child)), load_env_config("hard")
    assert cfg.rooms.door_width == (1.4, 1.5) and cfg.rooms.floor_size == hard.rooms.floor_size == (20.0, 14.0)
    assert dataclasses.replace(cfg, rooms=hard.rooms) == hard
    bad = write(tmp_path / "bad.yaml", "extends: default\nagent_hz: 7\n")
    with pytest.raises(ConfigError, match="agent_hz"):
        load_env_config(str(bad))


def test_dagger_teach_is_dagger_long_with_the_recipe_overrides():
    from falter_gym.agents.config import ImitateConfig, load_run_config

    teach = load_run_config(ImitateConfig, "dagger_teach", "agents")
    long = load_run_config(
        ImitateConfig,
        "dagger_long",
        "agents",
        ["name=dagger_teach", "expert=teacher", "policy.memory_map=48", "round_epochs=1", "select_rollouts=100"],
    )
    assert teach == long


def test_dagger_teach_nominal_and_smooth_are_dagger_teach_with_their_teachers():
    from falter_gym.agents.config import ImitateConfig, load_run_config

    for name in ("nominal", "smooth"):
        run = load_run_config(ImitateConfig, f"dagger_teach_{name}", "agents")
        overrides = [f"name=dagger_teach_{name}", f"expert=teacher_{name}"]
        assert run == load_run_config(ImitateConfig, "dagger_teach", "agents", overrides)


def test_dagger_teach_s41_is_dagger_teach_taught_by_teacher_s41():
    from falter_gym.agents.config import ImitateConfig, load_run_config

    run = load_run_config(ImitateConfig, "dagger_teach_s41", "agents")
    overrides = ["name=dagger_teach_s41", "expert=teacher_s41"]
    assert run == load_run_config(ImitateConfig, "dagger_teach", "agents", overrides)


def test_dagger_teach_takeover_is_dagger_teach_with_the_takeover():
    from falter_gym.agents.config import ImitateConfig, load_run_config

    run = load_run_config(ImitateConfig, "dagger_teach_takeover", "agents")
    overrides = ["name=dagger_teach_takeover", "takeover_clearance=0.05"]
    assert run == load_run_config(ImitateConfig, "dagger_teach", "agents", overrides)
    assert (run.takeover_lookahead, run.takeover_steps) == (0.5, 15)
    with pytest.raises(ConfigError, match="takeover_clearance"):
        load_run_config(ImitateConfig, "dagger_teach", "agents", ["takeover_clearance=-0.1"])


def test_dagger_teach_near_is_dagger_teach_with_the_clearance_weighted_loss():
    from falter_gym.agents.config import ImitateConfig, load_run_config

    run = load_run_config(ImitateConfig, "dagger_teach_near", "agents")
    overrides = ["name=dagger_teach_near", "clearance_weight=4.0"]
    assert run == load_run_config(ImitateConfig, "dagger_teach", "agents", overrides)
    assert (run.clearance_band, run.clearance_lookahead) == (0.25, 0.5)
    for bad in ("clearance_weight=-1", "clearance_band=0"):
        with pytest.raises(ConfigError, match=bad.split("=")[0]):
            load_run_config(ImitateConfig, "dagger_teach", "agents", [bad])


def test_ppo_finetune_teach_is_ppo_finetune_with_the_memory_image_and_a_kl_bound():
    from falter_gym.agents.config import TrainConfig, load_run_config

    run = load_run_config(TrainConfig, "ppo_finetune_teach", "agents")
    overrides = [
        "name=ppo_finetune_teach", "init_from=runs/dagger_teach_s0/model.zip", "total_timesteps=210000",
        "eval_freq=52500", "checkpoint_freq=52500", "policy.memory_map=48", "ppo.learning_rate=0.00001",
        "ppo.target_kl=0.01",
    ]  # fmt: skip
    assert run == load_run_config(TrainConfig, "ppo_finetune", "agents", overrides)
    assert (run.init_log_std, run.critic_warmup_steps, run.ppo.clip_range) == (-1.6, 20000, 0.1)


def test_ppo_finetune_anchor_is_ppo_finetune_teach_at_its_parents_step_with_the_dagger_dataset_as_anchor():
    from falter_gym.agents.config import TrainConfig, load_run_config

    run = load_run_config(TrainConfig, "ppo_finetune_anchor", "agents")
    overrides = [
        "name=ppo_finetune_anchor", "ppo.learning_rate=0.00005", "ppo.target_kl=null",
        "anchor.dataset=runs/dagger_teach_s0/dataset.npz", "anchor.steps=8", "anchor.batch_size=128",
        "anchor.learning_rate=0.0001",
    ]  # fmt: skip
    assert run == load_run_config(TrainConfig, "ppo_finetune_teach", "agents", overrides)
    assert run.ppo.learning_rate == load_run_config(TrainConfig, "ppo_finetune", "agents").ppo.learning_rate


def test_ppo_finetune_replay_is_ppo_finetune_teach_with_half_its_resets_replaying_the_dagger_models_failures():
    from falter_gym.agents.config import TrainConfig, load_run_config

    run = load_run_config(TrainConfig, "ppo_finetune_replay", "agents")
    overrides = [
        "name=ppo_finetune_replay",
        "replay.episodes=runs/dagger_teach_s0/train_eval.json",
        "replay.fraction=0.5",
    ]
    assert run == load_run_config(TrainConfig, "ppo_finetune_teach", "agents", overrides)
    assert load_run_config(TrainConfig, "ppo_finetune_teach", "agents").replay.episodes is None


def test_ppo_finetune_anchored_is_session_32s_command_line():
    """The preset is the config session 32's anchored runs resolved to (``ppo_finetune_anchor`` with its
    overrides), only its name differs."""
    from falter_gym.agents.config import TrainConfig, load_run_config

    run = load_run_config(TrainConfig, "ppo_finetune_anchored", "agents")
    overrides = [
        "name=ppo_finetune_anchored", "ppo.learning_rate=0.00001", "ppo.target_kl=0.01",
        "anchor.learning_rate=0.00001", "anchor.steps=2",
    ]  # fmt: skip
    assert run == load_run_config(TrainConfig, "ppo_finetune_anchor", "agents", overrides)
    assert (run.anchor.steps, run.anchor.batch_size, run.ppo.learning_rate) == (2, 128, 1e-5)


def test_ppo_finetune_online_is_the_anchored_recipe_with_the_teacher_labelling_half_its_minibatches():
    from falter_gym.agents.config import ImitateConfig, TrainConfig, load_run_config

    run = load_run_config(TrainConfig, "ppo_finetune_online", "agents")
    overrides = ["name=ppo_finetune_online", "anchor.online_expert=teacher", "anchor.online_fraction=0.5"]
    assert run == load_run_config(TrainConfig, "ppo_finetune_anchored", "agents", overrides)
    assert run.anchor.enabled and run.anchor.online_capacity == 100_000
    imitation = load_run_config(ImitateConfig, "dagger_teach", "agents")
    assert run.anchor.online_expert == imitation.expert  # the teacher of the DAgger model it starts from
