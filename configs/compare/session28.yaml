# Session 28: session 26's recipe (configs/agents/dagger_teach.yaml, four training seeds) against the same recipe
# with the expert taking the controls from the learner in its DAgger rollouts before a contact
# (configs/agents/dagger_teach_takeover.yaml), on the same 100 held-out Rooms-v0 episodes (offset 0) as
# configs/compare/session26.yaml. Every policy is scored against the default expert.
# The runs are not shipped: train them first (README, "Session 26" and "Session 28"), then
# `falter compare session28`; the committed report (docs/results/session28/) is the README's block
# results-session28.
name: session28
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger teach (session 26), policy: runs/dagger_teach_s0/model.zip, other_seeds: [runs/dagger_teach_s1/model.zip, runs/dagger_teach_s2/model.zip, runs/dagger_teach_s3/model.zip]}
  - {name: ... with the expert's takeover, policy: runs/dagger_take_s0/model.zip, other_seeds: [runs/dagger_take_s1/model.zip, runs/dagger_take_s2/model.zip]}
training_runs: [runs/dagger_teach_s0, runs/dagger_teach_s1, runs/dagger_teach_s2, runs/dagger_teach_s3, runs/dagger_take_s0, runs/dagger_take_s1, runs/dagger_take_s2]
workers: 2
videos: false
trajectory_episodes: 4
