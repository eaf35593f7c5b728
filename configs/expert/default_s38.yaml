# The default preset as it was up to session 38: configs/expert/default.yaml without session 39's two keys
# and session 40's layered search and speed-rise limit and session 41's hidden_radius (their dataclass values, off). The DAgger teachers extend it (their models
# were taught without those keys), and it is the baseline the README's session-39 figures are measured against
# (`falter expert --preset default_s38 ...`, `benchmarks/planner_speed.py --presets default default_s38`).
extends: default
unclear_bands_after: null
retreat_heights_in_place: false
layered_bands: false
layered_climb_cost: 1.0
map_speed_rise: null
hidden_radius: null
