# Session 27: session 26's recipe (configs/agents/dagger_teach.yaml, taught by configs/expert/teacher.yaml: 0.3 m
# height tolerance in every band) against the same recipe taught by configs/expert/teacher_nominal.yaml (0.3 m in
# the nominal band only; under hanging and over low obstacles the default's 0.08 m) and by
# configs/expert/teacher_smooth.yaml (teacher_nominal plus a linear slowdown from 0.08 m to a stop at 0.3 m in
# the other bands), training seed 0 each, on the same 100 held-out Rooms-v0 episodes (offset 0) as
# configs/compare/session26.yaml. Every policy is scored against the default expert.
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
  - {name: dagger teach (session 26; teacher.yaml), policy: runs/dagger_teach_s0/model.zip}
  - {name: ... taught by teacher_nominal.yaml, policy: runs/dagger_nom_s0/model.zip}
  - {name: ... taught by teacher_smooth.yaml, policy: runs/dagger_smooth_s0/model.zip}
training_runs: [runs/dagger_teach_s0, runs/dagger_nom_s0, runs/dagger_smooth_s0]
workers: 2
videos: false
trajectory_episodes: 4
