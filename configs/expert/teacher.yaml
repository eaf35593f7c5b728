# A DAgger teacher (session 26): the default preset with a wider height tolerance. In the default
# preset's `climb` mode the copter holds its horizontal motion while |target height - height| exceeds
# height_tolerance (0.08 m); a learner's heights wander more than the expert's own, so under the
# default teacher 42 % of the DAgger labels commanded a height change (21 % in the expert's own
# flights) and 93 % of those no forward motion. Tolerating 0.3 m nearly halves the climb-mode steps
# on a learner's flight (57 % -> 31 %, trace, session 25).
# The evaluated expert stays `default`: this preset flies worse on the validation worlds
# (0.900 success vs 0.932 on 400 episodes, README session 25).
# default_s38: the default without session 39's keys, which taught the README's DAgger models.
extends: default_s38
height_tolerance: 0.3
