# The default preset as it was in session 39: configs/expert/default.yaml without session 40's two changes,
# the layered search across the bands and the limit on the map path's speed rise (their dataclass values, off),
# and without session 41's growth of the unobserved cells beside the path (hidden_radius); the baseline of the README's session-40 figures
# (`falter expert --preset default_s39 ...`, `benchmarks/planner_speed.py --presets default default_s39`).
extends: default
layered_bands: false
layered_climb_cost: 1.0
map_speed_rise: null
hidden_radius: null
