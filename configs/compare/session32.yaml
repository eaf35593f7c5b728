# Session 32: the expert anchor with 2 steps a PPO update (configs/agents/ppo_finetune_anchored.yaml: the
# runs' ppo_finetune_anchor at 1e-5, target_kl 0.01, anchor.steps 2, anchor.learning_rate 1e-5) against the same seeds' unanchored fine-tuning
# (configs/agents/ppo_finetune_teach.yaml) and their DAgger models (configs/agents/dagger_teach.yaml),
# training seeds 0-2, all trained on session 32's host (faster than session 30's; the DAgger models differ
# from session 30's), on the same 100 held-out Rooms-v0 episodes (offset 0) as configs/compare/session30.yaml.
# The runs are not shipped: train them first (README, "Session 32"), then `falter compare session32`; the
# committed report (docs/results/session32/) is the README's block results-session32.
name: session32
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger teach, policy: runs/dagger_teach_s0/model.zip, other_seeds: [runs/dagger_teach_s1/model.zip, runs/dagger_teach_s2/model.zip]}
  - {name: "... + PPO fine-tuning (1e-5, target_kl 0.01)", policy: runs/ppo_ft_kl_s0/model.zip, other_seeds: [runs/ppo_ft_kl_s1/model.zip, runs/ppo_ft_kl_s2/model.zip]}
  - {name: "... + the same with the expert anchor (2 steps)", policy: runs/ppo_ft_anc2_s0/model.zip, other_seeds: [runs/ppo_ft_anc2_s1/model.zip, runs/ppo_ft_anc2_s2/model.zip]}
training_runs: [runs/dagger_teach_s0, runs/dagger_teach_s1, runs/dagger_teach_s2, runs/ppo_ft_kl_s0, runs/ppo_ft_kl_s1, runs/ppo_ft_kl_s2, runs/ppo_ft_anc2_s0, runs/ppo_ft_anc2_s1, runs/ppo_ft_anc2_s2]
workers: 2
videos: false
trajectory_episodes: 4
