# Session 27: session 26's recipe (configs/agents/dagger_teach.yaml) taught by configs/expert/teacher_nominal.yaml
# (the wide 0.3 m height tolerance in the nominal band only; under hanging and over low obstacles the default's
# 0.08 m) against the same recipe taught by configs/expert/teacher.yaml (0.3 m in every band: session 26's runs),
# for training seeds 0-2, on the same 100 held-out Rooms-v0 episodes (offset 0) as configs/compare/session26.yaml.
# Every policy is scored against the default expert. The rows show seed 0, the IQM and paired tables all seeds.
# The runs are not shipped: train them first (README, "Session 26" and "Session 27"), then
# `falter compare session27`; the committed report (docs/results/session27/) is the README's block
# results-session27.
name: session27
out_dir: docs/results
env:
  id: falter_gym/Rooms-v0
  config: default
split: test
episodes: 100
policies:
  - {name: expert, policy: expert}
  - {name: dagger teach taught by the nominal-band teacher, policy: runs/dagger_nom_s0/model.zip, other_seeds: [runs/dagger_nom_s1/model.zip, runs/dagger_nom_s2/model.zip]}
  - {name: ... taught by the teacher preset (session 26), policy: runs/dagger_teach_s0/model.zip, other_seeds: [runs/dagger_teach_s1/model.zip, runs/dagger_teach_s2/model.zip]}
training_runs: [runs/dagger_nom_s0, runs/dagger_nom_s1, runs/dagger_nom_s2, runs/dagger_teach_s0, runs/dagger_teach_s1, runs/dagger_teach_s2]
workers: 2
videos: false
trajectory_episodes: 4
