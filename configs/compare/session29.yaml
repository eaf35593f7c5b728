# Session 29: session 26's recipe (configs/agents/dagger_teach.yaml, four training seeds) against the same recipe
# with a clearance-weighted BC loss (configs/agents/dagger_teach_near.yaml), on the same 100 held-out Rooms-v0
# episodes (offset 0) as configs/compare/session26.yaml. Every policy is scored against the default expert.
# The runs are not shipped: train them first (README, "Session 26" and "Session 29"), then
# `falter compare session29`; the committed report (docs/results/session29/) is the README's block
# results-session29.
name: session29
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger teach (session 26), policy: runs/dagger_teach_s0/model.zip, other_seeds: [runs/dagger_teach_s1/model.zip, runs/dagger_teach_s2/model.zip, runs/dagger_teach_s3/model.zip]}
  - {name: ... clearance-weighted loss, policy: runs/dagger_near_s0/model.zip, other_seeds: [runs/dagger_near_s1/model.zip]}
training_runs: [runs/dagger_teach_s0, runs/dagger_teach_s1, runs/dagger_teach_s2, runs/dagger_teach_s3, runs/dagger_near_s0, runs/dagger_near_s1]
workers: 2
videos: false
trajectory_episodes: 4
