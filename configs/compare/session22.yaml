# Session 22: the memory-map DAgger of session 17 (dagger_long, policy.memory_map=48, round_epochs=1,
# select_rollouts=100) with every fitting minibatch's images randomly shifted by up to 2 px
# (augment_shift=2, falter_gym.agents.augment): session 21 found the selected model's climb direction
# fitted on its training aggregate (92 % of the labels' signs) and a coin toss on test worlds (54 %).
# Beside it the expert (the current default preset), on the same 100 held-out Rooms-v0 episodes as
# configs/compare/session17.yaml and session21.yaml (whose committed results.json hold session 17's and
# session 21's models per episode), training seed 0; the run's rollouts selected its last model (model
# 12), so its model 11 (fitted before the last round and the last round's 5 epochs) is a row too. The
# run is not shipped: train it first (README, "Session 22"), then `falter compare session22`; the
# committed report (docs/results/session22/) is the README's block results-session22.
name: session22
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map one pass shifted images selected by its rollouts, policy: runs/dagger_map_shift/model.zip}
  - {name: ... the shifted run's model 11, policy: runs/dagger_map_shift/rounds/round11.zip}
training_runs: [runs/dagger_map_shift]
workers: 2
videos: false
trajectory_episodes: 4
