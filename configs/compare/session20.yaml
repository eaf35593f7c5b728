# Session 20: the memory-map DAgger of session 17 (dagger_long, policy.memory_map=48, round_epochs=1,
# select_rollouts=100) with policy.memory_trail=true: the memory image has a fourth channel, the copter's own
# flown trail (frames spent per cell), so that the learner can tell how long it has hovered where it is
# and where it came from, on which the expert's back-offs depend; its rollouts selected its last model
# (round 12), so model.zip is rounds/round12.zip. Beside it session 17's run without the trail (its
# selected model) and the expert (the current default preset), on the same 100 held-out
# Rooms-v0 episodes as configs/compare/session17.yaml, training seed 0. The runs are not shipped: train
# them first (README, "Session 17" and "Session 20"), then `falter compare session20`; the committed
# report (docs/results/session20/) is the README's block results-session20.
name: session20
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map one pass selected by its rollouts, policy: runs/dagger_map_sel/model.zip}
  - {name: ... with the trail channel selected by its rollouts, policy: runs/dagger_map_trail/model.zip}
training_runs: [runs/dagger_map_sel, runs/dagger_map_trail]
workers: 2
videos: false
trajectory_episodes: 4
