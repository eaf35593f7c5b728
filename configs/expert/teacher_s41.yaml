# A DAgger teacher with session 41's default (session 42): the teacher preset's one change (height_tolerance
# 0.3 m instead of 0.08, see teacher.yaml) on the current default instead of default_s38, so the learner is
# taught by the expert it is measured against, with sessions 39-41's keys on (unclear bands, layered bands,
# the map speed rise, hidden_radius with its peeks). Measured (README, "Session 42"): DAgger taught by it
# beats the teacher.yaml-taught recipe on 200 validation worlds (0.755 against 0.705 success).
extends: default
height_tolerance: 0.3
