# A DAgger teacher (session 26): the default preset with a wider height tolerance. In the default
# preset's `climb` mode the copter holds its horizontal motion while |target height - height| exceeds
# height_tolerance (0.08 m); a learner's heights wander more than the expert's own, so 42 % of the
# DAgger labels under the default teacher said "stop and change height" (21 % in the expert's own
# flights). Tolerating 0.3 m halves the climb-mode steps on a learner's flights (trace, session 25).
# The evaluated expert stays `default`: this preset flies worse on the validation worlds
# (0.900 success vs 0.932 on 400 episodes, README session 25).
extends: default
height_tolerance: 0.3
