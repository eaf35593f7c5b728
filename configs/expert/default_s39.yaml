# The default preset as it was in session 39: configs/expert/default.yaml without session 40's layered search
# across the bands (its dataclass values, off); the baseline of the README's session-40 figures
# (`falter expert --preset default_s39 ...`, `benchmarks/planner_speed.py --presets default default_s39`).
extends: default
layered_bands: false
layered_climb_cost: 1.0
