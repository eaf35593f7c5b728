# Session 17: the memory-map DAgger of session 14's one-pass recipe (dagger_long, policy.memory_map=48,
# round_epochs=1) with select_rollouts=100: model.zip is the round's learner whose own DAgger rollouts
# succeeded most; beside it the same runs' last model (rounds/round12.zip, what model.zip was before), two
# training seeds each, and the expert (the current default preset), on the same 100 held-out Rooms-v0
# episodes as configs/compare/session11.yaml. The runs are not shipped: train them first (README,
# "Session 17"), then `falter compare session17`; the committed report (docs/results/session17/) is the
# README's block results-session17.
name: session17
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map one pass selected by its rollouts, policy: runs/dagger_map_sel/model.zip, other_seeds: [runs/dagger_map_sel_s1/model.zip]}
  - {name: ... the same runs' last model, policy: runs/dagger_map_sel/rounds/round12.zip, other_seeds: [runs/dagger_map_sel_s1/rounds/round12.zip]}
training_runs: [runs/dagger_map_sel, runs/dagger_map_sel_s1]
workers: 2
videos: false
trajectory_episodes: 4
