# Session 21: the memory-map DAgger of session 17 (dagger_long, policy.memory_map=48, round_epochs=1,
# select_rollouts=100) fitted by the Laplace likelihood (loss=laplace): an absolute instead of a squared
# action error, so that where one observation is followed by either of two of the expert's commands the
# policy's mean goes to the more frequent one rather than between them. Beside it session 17's run
# (the Gaussian likelihood, its selected model) and the expert (the current default preset), on the same
# 100 held-out Rooms-v0 episodes as configs/compare/session17.yaml, training seed 0; the Laplace run's
# rollouts selected its model 4 (rounds/round4.zip), so its last model (round 12) is a row too. The runs are not
# shipped: train them first (README, "Session 17" and "Session 21"), then `falter compare session21`; the
# committed report (docs/results/session21/) is the README's block results-session21.
name: session21
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map one pass selected by its rollouts, policy: runs/dagger_map_sel/model.zip}
  - {name: ... fitted by the Laplace likelihood selected by its rollouts, policy: runs/dagger_map_laplace/model.zip}
  - {name: ... the Laplace run's last model, policy: runs/dagger_map_laplace/rounds/round12.zip}
training_runs: [runs/dagger_map_sel, runs/dagger_map_laplace]
workers: 2
videos: false
trajectory_episodes: 4
