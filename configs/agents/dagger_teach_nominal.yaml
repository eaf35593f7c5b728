# dagger_teach taught by configs/expert/teacher_nominal.yaml (session 27): the wide height tolerance
# in the nominal band only. `falter imitate dagger_teach_nominal seed=N --workers 2`: 35.8 min on 2 cores for
# seed 0, which scored 0.65 on the 100 test episodes against dagger_teach's 0.75 (README, "Session 27").
extends: dagger_teach
name: dagger_teach_nominal
expert: teacher_nominal
