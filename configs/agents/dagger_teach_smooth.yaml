# dagger_teach taught by configs/expert/teacher_smooth.yaml (session 27): the wide height tolerance in the
# nominal band, a slowdown with the height error in the others.
# `falter imitate dagger_teach_smooth seed=N --workers 2` (~35 min on 2 cores).
extends: dagger_teach
name: dagger_teach_smooth
expert: teacher_smooth
