# Session 23: training seeds 0, 1 and 2 of session 17's recipe (dagger_long, policy.memory_map=48,
# round_epochs=1, select_rollouts=100): model.zip is the model whose own DAgger rollouts succeeded most
# (selection.json: model 11 for seed 0, as in session 17's run, model 4 for seed 1, model 12, the last, for
# seed 2), beside it the runs' last models (rounds/round12.zip) and the expert (the current default
# preset), on the same 100 held-out Rooms-v0 episodes as configs/compare/session17.yaml, session21.yaml and
# session22.yaml. The rows show seed 1, the IQM table all three seeds. The runs are not shipped: train them
# first (README, "Session 23"), then `falter compare session23`; the committed report
# (docs/results/session23/) is the README's block results-session23.
name: session23
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger long memory map one pass selected by its rollouts, policy: runs/dagger_map_sel_s1/model.zip, other_seeds: [runs/dagger_map_sel_s0/model.zip, runs/dagger_map_sel_s2/model.zip]}
  - {name: ... the runs' last models, policy: runs/dagger_map_sel_s1/rounds/round12.zip, other_seeds: [runs/dagger_map_sel_s0/rounds/round12.zip, runs/dagger_map_sel_s2/rounds/round12.zip]}
training_runs: [runs/dagger_map_sel_s0, runs/dagger_map_sel_s1, runs/dagger_map_sel_s2]
workers: 2
videos: false
trajectory_episodes: 4
