# Session 11: the expert of session 11 (squeeze, band_after_retreat) and two DAgger agents it taught at
# dagger_long's data size (configs/agents/dagger_long.yaml), without and with its obstacle memory as a
# second image (policy.memory_map=48), beside random actions and the shipped model (models/dagger/), on the same 100
# held-out Rooms-v0 episodes as configs/compare/full.yaml (whose other rows' runs were not on this
# session's machine). Both models are shipped (models/README.md).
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
  - {name: dagger long memory map (expert s11), policy: models/dagger_long_map/model.zip}   # policy.memory_map=48
training_runs: [models/dagger_long, models/dagger_long_map]
workers: 2
videos: false
trajectory_episodes: 4
