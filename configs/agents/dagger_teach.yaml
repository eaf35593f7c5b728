# The best DAgger recipe so far (session 26): dagger_long (200 expert episodes, 12 rounds of 100
# learner-driven episodes) with the expert's obstacle memory as a second image, one pass over the
# aggregate per round, the model chosen by 100 rollouts of its own, and taught by
# configs/expert/teacher.yaml, which does not stop the learner to correct small height errors.
# `falter imitate dagger_teach seed=N --workers 2`: ~33 min on 2 cores (README, "Session 26").
extends: dagger_long
name: dagger_teach
expert: teacher
policy:
  memory_map: 48
round_epochs: 1
select_rollouts: 100
