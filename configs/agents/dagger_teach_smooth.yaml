# dagger_teach taught by configs/expert/teacher_smooth.yaml (session 27): the wide height tolerance in the
# nominal band, a slowdown with the height error in the others.
# `falter imitate dagger_teach_smooth seed=N --workers 2`: 33.8 min on 2 cores for seed 0, which scored 0.66 on
# the 100 test episodes against dagger_teach's 0.75 (README, "Session 27").
extends: dagger_teach
name: dagger_teach_smooth
expert: teacher_smooth
