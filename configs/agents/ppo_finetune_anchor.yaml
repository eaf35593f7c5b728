# PPO fine-tuning of session 26's DAgger recipe with an expert anchor (session 31): ppo_finetune_teach
# at ppo_finetune's learning rate (5e-5, where the unanchored run fell from 0.650 to 0.240 success on 200
# validation worlds; like that run, without the target_kl guard), and after each PPO update 8 Adam steps (128 samples each, lr 1e-4) on the squared
# error between the actor's mean action and the expert's on the DAgger run's own dataset
# (falter_gym.agents.anchor). Seed 0's 210k steps took 21.0 min on 2 cores (unanchored at 1e-5: 19.0).
# Measured (README, "Session 31"): 0.570 / 0.350 success / collision on those worlds, above the
# unanchored run and below the DAgger start (0.650 / 0.310).
# `falter train ppo_finetune_anchor name=ppo_ft_anchor_sN seed=N init_from=runs/dagger_teach_sN/model.zip
#  anchor.dataset=runs/dagger_teach_sN/dataset.npz`
extends: ppo_finetune_teach
name: ppo_finetune_anchor
ppo:
  learning_rate: 0.00005
  target_kl: null
anchor:
  dataset: runs/dagger_teach_s0/dataset.npz
  steps: 8
  batch_size: 128
  learning_rate: 0.0001
