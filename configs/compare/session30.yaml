# Session 30: session 26's DAgger runs (configs/agents/dagger_teach.yaml, training seeds 0-3) fine-tuned by PPO
# (configs/agents/ppo_finetune_teach.yaml: 210k steps, learning rate 1e-5, target_kl 0.01, each seed from the
# same seed's DAgger model), and seed 0 fine-tuned with ppo_finetune's step size (learning rate 5e-5, no KL
# bound), on the same 100 held-out Rooms-v0 episodes (offset 0) as configs/compare/session26.yaml. Every
# policy is scored against the default expert. The runs are not shipped: train them first (README, "Session
# 26" and "Session 30"), then `falter compare session30`; the committed report (docs/results/session30/) is
# the README's block results-session30.
name: session30
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger teach (session 26), policy: runs/dagger_teach_s0/model.zip, other_seeds: [runs/dagger_teach_s1/model.zip, runs/dagger_teach_s2/model.zip, runs/dagger_teach_s3/model.zip]}
  - {name: "... + PPO fine-tuning (learning rate 1e-5, target_kl 0.01)", policy: runs/ppo_ft_kl_s0/model.zip, other_seeds: [runs/ppo_ft_kl_s1/model.zip, runs/ppo_ft_kl_s2/model.zip, runs/ppo_ft_kl_s3/model.zip]}
  - {name: "... + PPO fine-tuning (learning rate 5e-5)", policy: runs/ppo_ft_teach_s0/model.zip}
training_runs: [runs/dagger_teach_s0, runs/dagger_teach_s1, runs/dagger_teach_s2, runs/dagger_teach_s3, runs/ppo_ft_kl_s0, runs/ppo_ft_kl_s1, runs/ppo_ft_kl_s2, runs/ppo_ft_kl_s3, runs/ppo_ft_teach_s0]
workers: 2
videos: false
trajectory_episodes: 4
