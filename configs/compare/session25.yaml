# Session 25: session 17's recipe (dagger_long, policy.memory_map=48, round_epochs=1, select_rollouts=100)
# with a recurrent policy (policy.lstm_hidden=128: sb3_contrib RecurrentPPO, an LSTM before the actor head,
# fitted on burned-in windows of 32 steps) against the same recipe feed-forward (session 23's runs), for
# training seeds 0 and 1, on the same 100 held-out Rooms-v0 episodes (offset 0) as
# configs/compare/session24.yaml. The rows show seed 0, the IQM and paired tables both seeds.
# The runs are not shipped: train them first (README, "Session 23" and "Session 25"), then
# `falter compare session25`; the committed report (docs/results/session25/) is the README's block
# results-session25.
name: session25
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map one pass LSTM selected by its rollouts, policy: runs/dagger_lstm_s0/model.zip, other_seeds: [runs/dagger_lstm_s1/model.zip]}
  - {name: ... feed-forward (session 23), policy: runs/dagger_map_sel_s0/model.zip, other_seeds: [runs/dagger_map_sel_s1/model.zip]}
training_runs: [runs/dagger_lstm_s0, runs/dagger_lstm_s1, runs/dagger_map_sel_s0, runs/dagger_map_sel_s1]
workers: 2
videos: false
trajectory_episodes: 4
