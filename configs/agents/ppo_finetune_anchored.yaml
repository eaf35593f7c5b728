# Session 32's fine-tuning recipe: ppo_finetune_teach (learning rate 1e-5, target_kl 0.01, the memory image,
# 210k steps) with the expert anchor of session 31 at a quarter of its pull: after each PPO update 2 Adam
# steps (128 samples each, lr 1e-5) on the squared error between the actor's mean action and the expert's on
# the DAgger run's own dataset (falter_gym.agents.anchor). The same config as session 32's command line
# `falter train ppo_finetune_anchor ... ppo.learning_rate=0.00001 ppo.target_kl=0.01 anchor.learning_rate=0.00001
#  anchor.steps=2` (tests/test_config.py). 5.3-10.6 min on session 32's host (unanchored: 5.3-5.7).
# Measured (README, "Session 32"): above both its DAgger model and the unanchored fine-tuning in all four seeds
# run (200 validation worlds); on the 100 test episodes IQM success 0.78 [0.71, 0.82] over seeds 0-2, against
# 0.65 unanchored, 0.64 DAgger and the expert's 0.87.
# `falter train ppo_finetune_anchored name=ppo_ft_anc2_sN seed=N init_from=runs/dagger_teach_sN/model.zip
#  anchor.dataset=runs/dagger_teach_sN/dataset.npz`
extends: ppo_finetune_teach
name: ppo_finetune_anchored
anchor:
  dataset: runs/dagger_teach_s0/dataset.npz
  steps: 2
  batch_size: 128
  learning_rate: 0.00001
