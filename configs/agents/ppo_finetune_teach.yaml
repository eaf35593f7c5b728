# PPO fine-tuning of session 26's best DAgger recipe (configs/agents/dagger_teach.yaml, `falter imitate
# dagger_teach name=dagger_teach_sN seed=N`), session 30: ppo_finetune's recipe (sigma ~0.2, the value
# head fitted alone for the first 20k steps) with the memory image and a fifth of its learning rate, SB3's
# target_kl as a guard. At ppo_finetune's learning rate (5e-5) the same run's clip fraction was 0.26-0.52 per
# update and it fell from 0.650 to 0.240 success on 200 validation worlds; at 1e-5 it was 0.03-0.21 (four
# seeds), and the KL bound ended only 0-4 of each run's 820 epochs early (README, "Session 30").
# 210k steps: 16-19 min on 2 cores, beside the DAgger run's ~33 min: inside the 60-minute budget.
# `falter train ppo_finetune_teach name=ppo_ft_kl_sN seed=N init_from=runs/dagger_teach_sN/model.zip`
extends: ppo_finetune
name: ppo_finetune_teach
init_from: runs/dagger_teach_s0/model.zip
total_timesteps: 210000
eval_freq: 52500
checkpoint_freq: 52500
policy:
  memory_map: 48
ppo:
  learning_rate: 0.00001
  target_kl: 0.01
