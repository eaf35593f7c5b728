# Session 43: the anchored fine-tuning of session 42 (configs/agents/ppo_finetune_anchored.yaml at
# total_timesteps=420000 from the DAgger models taught by configs/expert/teacher_s41.yaml) with the uniform
# mean of its last four checkpoints' weights (`falter average`, SWA), beside the expert, on the 1000 held-out
# Rooms-v0 episodes of configs/compare/agents_1000.yaml (seeds 10^6 .. 10^6+999). Rows: the model the 200
# validation worlds chose (session 42's run continued to 580k steps, its 420k..577.5k checkpoints averaged),
# and the recipe run fresh (not resumed) to 420k, its last model and its average, for training seeds 0 (the
# rows) and 1 (the IQM table). The runs are not shipped: train them first (README, "Session 43"), then `falter
# compare session43` (35 min on 2 cores); the committed report (docs/results/session43/) is the README's block
# results-session43.
name: session43
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 1000
policies:
  - {name: expert, policy: expert}
  - {name: "dagger + ppo 580k, swa (seed 0, resumed)", policy: runs/swa_ppo_ft_anc41_580k_s0/model.zip}
  - {name: "dagger + ppo 420k", policy: runs/ppo_ft_anc41f_420k_s0/model.zip, other_seeds: [runs/ppo_ft_anc41_420k_s1/model.zip]}
  - {name: "dagger + ppo 420k, swa", policy: runs/swa_ppo_ft_anc41f_420k_s0/model.zip, other_seeds: [runs/swa_ppo_ft_anc41_420k_s1/model.zip]}
training_runs: [runs/ppo_ft_anc41_580k_s0, runs/ppo_ft_anc41f_420k_s0, runs/ppo_ft_anc41_420k_s1]
workers: 2
videos: false
trajectory_episodes: 4
