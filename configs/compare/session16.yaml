# Session 16: the memory-map DAgger with three passes over the aggregate after each round but the last
# (dagger_long, policy.memory_map=48, round_epochs=3), after session 16's imitation changes (the learner
# sees every frame of a DAgger round; channels-last fitting), two training seeds, beside the expert (the
# current default preset), on the same 100 held-out Rooms-v0 episodes as configs/compare/session11.yaml.
# 53.9 min of training for seed 0 on a 2-core AMD EPYC. The runs are not shipped: train them first
# (README, "Session 16"), then `falter compare session16`; the committed report (docs/results/session16/)
# is the README's block results-session16.
name: session16
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map three passes a round, policy: runs/dagger_map_e3/model.zip, other_seeds: [runs/dagger_map_e3_s1/model.zip]}
training_runs: [runs/dagger_map_e3, runs/dagger_map_e3_s1]
workers: 2
videos: false
trajectory_episodes: 4
