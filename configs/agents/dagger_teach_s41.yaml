# dagger_teach (session 26's recipe: 200 expert episodes, 12 rounds of 100 learner-driven episodes, the
# obstacle memory as a second image, one pass a round, the model chosen by 100 rollouts of its own) taught by
# configs/expert/teacher_s41.yaml: the current default with the wider height tolerance (session 42).
# `falter imitate dagger_teach_s41 name=dagger_teach41_s0 seed=0 --workers 2`: 24.6 min on 2 cores (session 41).
extends: dagger_teach
name: dagger_teach_s41
expert: teacher_s41
