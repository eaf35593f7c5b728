# Session 26: session 17's recipe (dagger_long, policy.memory_map=48, round_epochs=1, select_rollouts=100)
# taught by configs/expert/teacher.yaml (the default expert with height_tolerance 0.3: fewer "stop and
# change height" labels on the learner's wandering heights) against the same recipe taught by the default
# expert (session 24's row: session 23's runs for seeds 0-2 and seed 3's rollout pick), for training seeds
# 0-3, on the same 100 held-out Rooms-v0 episodes (offset 0) as configs/compare/session24.yaml. Every
# policy is scored against the default expert. The rows show seed 0, the IQM and paired tables all seeds.
# The runs are not shipped: train them first (README, "Session 23", "Session 24" and "Session 26"), then
# `falter compare session26`; the committed report (docs/results/session26/) is the README's block
# results-session26.
name: session26
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map one pass selected by its rollouts taught by the teacher preset, policy: runs/dagger_teach_s0/model.zip, other_seeds: [runs/dagger_teach_s1/model.zip, runs/dagger_teach_s2/model.zip, runs/dagger_teach_s3/model.zip]}
  - {name: ... taught by the default expert (session 24), policy: runs/dagger_map_sel_s0/model.zip, other_seeds: [runs/dagger_map_sel_s1/model.zip, runs/dagger_map_sel_s2/model.zip, runs/dagger_map_val_s3/rounds/round10.zip]}
training_runs: [runs/dagger_teach_s0, runs/dagger_teach_s1, runs/dagger_teach_s2, runs/dagger_teach_s3, runs/dagger_map_sel_s0, runs/dagger_map_sel_s1, runs/dagger_map_sel_s2, runs/dagger_map_val_s3]
workers: 2
videos: false
trajectory_episodes: 4
