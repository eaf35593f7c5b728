# Session 15: the one-pass-a-round memory-map DAgger (dagger_long, policy.memory_map=48, round_epochs=1:
# 38-45 min of training on a 2-core AMD EPYC, inside the 60-min budget where the full recipe would take
# ~78 min there), three training seeds, beside the expert (the current default preset), on the same 100
# held-out Rooms-v0 episodes as configs/compare/session11.yaml. The runs are not shipped (no better than
# the shipped ones): train them first (README, "Session 15"), then `falter compare session15`; the
# committed report (docs/results/session15/) is the README's block results-session15.
name: session15
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map one pass a round, policy: runs/dagger_map_re1/model.zip, other_seeds: [runs/dagger_map_re1_s1/model.zip, runs/dagger_map_re1_s2/model.zip]}
training_runs: [runs/dagger_map_re1, runs/dagger_map_re1_s1, runs/dagger_map_re1_s2]
workers: 2
videos: false
trajectory_episodes: 4
