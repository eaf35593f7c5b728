# Session 19: the memory-map DAgger of session 17 (dagger_long, policy.memory_map=48, round_epochs=1,
# select_rollouts=100) with ema_decay=0.999: every learner that flies a round, every kept round and
# model.zip are an exponential moving average of the policy's weights over the run's minibatch steps.
# Its rollouts selected its last model (round 12), so model.zip is rounds/round12.zip. Beside it session
# 17's run without the average (its selected model and its last one) and the expert (the current
# default preset), on the same 100 held-out Rooms-v0 episodes as configs/compare/session17.yaml, training
# seed 0. The runs are not shipped: train them first (README, "Session 17" and "Session 19"), then
# `falter compare session19`; the committed report (docs/results/session19/) is the README's block
# results-session19.
name: session19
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
  - {name: ... with a weight average (ema 0.999) selected by its rollouts, policy: runs/dagger_map_ema/model.zip}
training_runs: [runs/dagger_map_sel, runs/dagger_map_ema]
workers: 2
videos: false
trajectory_episodes: 4
