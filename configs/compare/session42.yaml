# Session 42: the anchored PPO fine-tuning of the DAgger model taught by configs/expert/teacher_s41.yaml, at
# the recipe's 210k steps (configs/agents/ppo_finetune_anchored.yaml) and continued with `--resume` to 420k
# (total_timesteps=420000), beside the expert, on the 1000 held-out Rooms-v0 episodes of
# configs/compare/agents_1000.yaml (seeds 10^6 .. 10^6+999). Training seed 0. The runs are not shipped, the
# 420k model is (models/ppo_ft_anc41_420k/): train them first (README, "Session 42"), then
# `falter compare session42` (~15 min on 2 cores); the committed report (docs/results/session42/) is the
# README's block results-session42.
name: session42
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 1000
policies:
  - {name: expert, policy: expert}
  - {name: "dagger + ppo (anchored, 210k steps)", policy: runs/ppo_ft_anc41_s0/model.zip}
  - {name: "dagger + ppo (anchored, 420k steps)", policy: runs/ppo_ft_anc41_420k_s0/model.zip}
training_runs: [runs/dagger_teach41_s0, runs/ppo_ft_anc41_s0, runs/ppo_ft_anc41_420k_s0]
workers: 2
videos: false
trajectory_episodes: 4
