# dagger_teach taught by configs/expert/teacher_nominal.yaml (session 27): the wide height tolerance
# in the nominal band only. `falter imitate dagger_teach_nominal seed=N --workers 2` (~33 min on 2 cores).
extends: dagger_teach
name: dagger_teach_nominal
expert: teacher_nominal
