# Session 11: two DAgger agents that session 11's expert (squeeze, band_after_retreat) taught at
# dagger_long's data size (configs/agents/dagger_long.yaml), without and with its obstacle memory as a
# second image (policy.memory_map=48), beside the expert (the current default preset: session 12's when
# last run), random actions and the shipped model (models/dagger/), on the same 100 held-out Rooms-v0
# episodes as configs/compare/full.yaml (whose other rows' runs were not on this session's machine). The
# memory-map agent has three training seeds (session 12 trained seeds 1 and 2 with session 11's expert):
# its row is seed 0, the IQM table below the main one is over all three; session 13 added the three seeds'
# mean action (an ensemble: 160 min of training in all, over the 60-min budget). All models are shipped
# (models/README.md).
name: session11
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: random, policy: random}
  - {name: dagger (shipped), policy: models/dagger/model.zip}   # DAgger seed 2, sessions 5-8's expert
  - {name: dagger long (expert s11), policy: models/dagger_long/model.zip}
  - {name: dagger long memory map (expert s11), policy: models/dagger_long_map/model.zip, other_seeds: [models/dagger_long_map_s1/model.zip, models/dagger_long_map_s2/model.zip]}   # policy.memory_map=48
  - {name: dagger long memory map x3 (ensemble), policy: 'ensemble:models/dagger_long_map/model.zip,models/dagger_long_map_s1/model.zip,models/dagger_long_map_s2/model.zip'}   # the three seeds' mean action
training_runs: [models/dagger_long, models/dagger_long_map, models/dagger_long_map_s1, models/dagger_long_map_s2]
workers: 2
videos: false
trajectory_episodes: 4
