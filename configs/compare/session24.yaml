# Session 24: session 17's recipe (dagger_long, policy.memory_map=48, round_epochs=1, select_rollouts=100)
# with the model chosen on held-out worlds instead of by its own rollouts (select_episodes=100: each kept
# candidate, models 4-12, flies the held-out episodes from offset 500000, those falter train's EvalCallback
# watches): session 23's runs of training seeds 0, 1, 2 by `falter select RUN --episodes 100 --name
# dagger_map_val_sN`, seed 3 trained with select_episodes=100 in the run (its rollout pick, model 10, is
# rounds/round10.zip). Beside them the rollout picks and the expert, on the same 100 held-out Rooms-v0
# episodes (offset 0) as configs/compare/session23.yaml. The rows show seed 0, the IQM table all four seeds.
# The runs are not shipped: train and select them first (README, "Session 23" and "Session 24"), then
# `falter compare session24`; the committed report (docs/results/session24/) is the README's block
# results-session24.
name: session24
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map one pass selected on held-out worlds, policy: runs/dagger_map_val_s0/model.zip, other_seeds: [runs/dagger_map_val_s1/model.zip, runs/dagger_map_val_s2/model.zip, runs/dagger_map_val_s3/model.zip]}
  - {name: ... selected by its rollouts (session 23), policy: runs/dagger_map_sel_s0/model.zip, other_seeds: [runs/dagger_map_sel_s1/model.zip, runs/dagger_map_sel_s2/model.zip, runs/dagger_map_val_s3/rounds/round10.zip]}
training_runs: [runs/dagger_map_sel_s0, runs/dagger_map_sel_s1, runs/dagger_map_sel_s2, runs/dagger_map_val_s3]
workers: 2
videos: false
trajectory_episodes: 4
