# Session 17: the memory-map DAgger of session 14's one-pass recipe (dagger_long, policy.memory_map=48,
# round_epochs=1) with select_rollouts=100: model.zip is the round's learner whose own DAgger rollouts
# succeeded most (selection.json); beside it the same run's last model (rounds/round12.zip, what model.zip was
# before) and the mean action of the three models whose rollouts succeeded most (rounds 11, 5, 12), one
# training seed (session 18 retrained seed 0 on a host about 2.3x slower; no time left for seed 1), and
# the expert (the current default preset), on the same 100 held-out Rooms-v0 episodes as
# configs/compare/session11.yaml. The runs are not shipped: train them first (README,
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
  - {name: dagger long memory map one pass selected by its rollouts, policy: runs/dagger_map_sel/model.zip}
  - {name: ... the same run's last model, policy: runs/dagger_map_sel/rounds/round12.zip}
  - {name: ... the mean of its three best by rollouts, policy: "ensemble:runs/dagger_map_sel/rounds/round11.zip,runs/dagger_map_sel/rounds/round5.zip,runs/dagger_map_sel/rounds/round12.zip"}
training_runs: [runs/dagger_map_sel]
workers: 2
videos: false
trajectory_episodes: 4
