# The tuned FALTER expert: the per-frame pipeline plus a 2.5D obstacle memory and map A* (planner: mapping).
# Every key is documented in falter_gym/baselines/expert.py (ExpertConfig).
base_rect_wh: [150, 50]
base_image_wh: [640, 480]
rect_margin: 1.3
far_levels: [3.0, 2.4, 1.9, 1.5]
min_blob_area: 0.002
kalman_sensor_var: 2.0
# Mapping planner (session 3): walls of the known floor map in the memory from the start, turn toward
# the path before flying it beyond the current frame's tube check (25 deg), never plan closer than 0.07 m
# (half a map cell's diagonal) beyond the guard radius, and back off along the own trail when stuck.
use_floor_map: true
map_turn_first_deg: 25.0
min_margin: 0.07
stuck_frames: 45
backtrack_distance: 1.5
# Session 4: back off (at most twice) to look under/over an obstacle the camera came too close to see
# the gap of; climb in place into a band above without seeing the own cell there (the camera cannot
# look up), unless an obstacle is mapped in that band within 1.5 m (one flown under).
probe_retreats: 2
climb_blind: true
climb_blind_distance: 1.5
# Session 5: a pixel at the minimum depth (an obstacle nearer than 0.9 m) whose ray meets a known wall is
# not mapped: its clamped point lies beyond the wall, in the door beside it (held-out seed 10^6+92).
map_skip_near: true
# Session 9: change height in place to look through the unobserved gap under/over the obstacle in the way
# (at most twice per episode), and change height in place only where the copter's whole disc has been
# observed in the target band (fewer collisions: validation seeds 1.5*10^6 + 0..399, README).
look_changes: 2
observed_height_change: true
# Session 9: a fourth band at 2.55 m flies over boxes up to 2.3 m tall, which the 2.3 m band's
# 2.05 m floor closes; the world generator counts any box leaving a 0.8 m gap under the ceiling as one
# to fly over (tops up to 2.2 m). Nominal first; the rest in the order height changes are tried.
band_centres: [1.5, 0.7, 2.3, 2.55]
# Session 9: a pixel at the minimum depth also maps a point at 0.75 m along its ray (the obstacle is nearer
# than 0.9 m; its clamped point alone maps the face too far away: validation collisions 0.060 -> 0.043).
near_fill: 0.75
# Session 10: the current frame's tube check follows the map path's segments; the straight line to the
# next vertex, extended to 2.2 m, braked at walls beyond the path's corners again and again (validation
# timeouts 0.105 -> 0.085, success 0.853 -> 0.863; test success 0.785 -> 0.830, README).
tube_follows_path: true
# Session 10: after one stall (stuck_frames braking in a row) the copter plans its own route to the goal over
# its memory and follows it instead of the env route (which ignores clutter): a door closed by clutter is
# passed round through another (validation success 0.863 -> 0.895, timeouts 0.085 -> 0.052; README).
reroute_stalls: 1
# Session 10: the braking count survives a frame or two of flight in place: it starts afresh once the copter
# has got 0.6 m away (validation success 0.895 -> 0.905; test 0.850 -> 0.860).
stuck_progress: 0.6
# Session 10: horizontal motion waits until the height is within 0.08 m of the band: 0.15 m let the copter fly
# over boxes with its body (0.25 m tall, tilted in flight) below the band it had checked (2.05 m up) and clip
# them (validation collisions 0.048 -> 0.022; test 0.060 both).
height_tolerance: 0.08
# Session 11: squeeze through at the guard radius itself (margin 0) after 30 frames without a map path. With
# 90 frames the squeeze never came: a stalled copter backs off after stuck_frames (45) braking frames and
# flies back with a normal margin, which restarts the count; the env's feasibility check has no margin, and
# some doors are passable only with less than min_margin (validation success 0.922 -> 0.940, collisions
# 0.022 -> 0.028, timeouts 0.055 -> 0.033; test 0.865 -> 0.895, collisions 0.060 both; README).
squeeze_margin: 0.0
squeeze_after: 30
# Session 11: after backing off along the trail (down under a hanging obstacle flown under, say) the band is
# the one nearest the copter's height, so a climb from there is checked as a height change (observed disc);
# and the observed check is dropped after 90 frames without a path, as before the squeeze came at 30
# (validation collisions 0.028 -> 0.022, timeouts 0.033 -> 0.037; test unchanged).
band_after_retreat: true
observed_after: 90
# Session 12: a target out of reach in every band also gets a partial path in the copter's current band when
# the nominal band has none: flying over low clutter in the 2.55 m band (or under a beam at 0.7 m), its own
# cell closed in the nominal band, the copter had no path at all, braked, backed off and came back, again and again
# (Corridor-v0 validation, 50 episodes: success 0.50 -> 0.64, collisions 0.26 -> 0.18, 69 % -> 74 % of the
# corridor flown; Rooms-v0 validation 400: 0.940 -> 0.932, collisions 0.022 -> 0.028; README).
partial_in_current_band: true
# Session 39: after 20 frames in a row without a map path, a band in which the target is reachable is
# tried even where the first obstacle across the straight corridor has not been seen absent at its height
# (a pillar in the corridor with a hanging box beside it, passed under: Corridor-v0 world 1.5*10^6 + 87, which
# braked and backed off for the whole episode); and a back-off changes height only in place where the trail
# did, so that the more frequent height changes are not undone on a diagonal (the new collisions without
# it: rising into a hanging box, sinking onto a pillar's neighbour while backing off). Tuned on Corridor-v0
# validation 1.5*10^6 + 0..99 (success 0.57 -> 0.56, collisions 0.18 -> 0.15, flown 70 % -> 73 %) and Rooms-v0
# validation 1.5*10^6 + 400..1199 (0.907 / 0.050 / 0.043 -> 0.917 / 0.051 / 0.031); confirmed on Corridor-v0
# validation 1.5*10^6 + 100..299 (0.550 / 0.220 / 0.230 -> 0.605 / 0.180 / 0.215, flown 72 % -> 77 %). README.
unclear_bands_after: 20
retreat_heights_in_place: true
# Session 40: where the target is out of reach in every band alone, plan across the bands (layered A*: one
# layer per band, joined by height changes in place at cells whose copter-sized disc is observed in both):
# out from under a hanging box sideways, climb, fly over the table beyond it (Corridor-v0 world 1.5*10^6 + 137,
# which backed off and came back until the limit); one metre of height change costs half a metre of flight.
# Tuned on Corridor-v0 validation 1.5*10^6 + 0..299 (0.590 / 0.170 / 0.240 -> 0.637 / 0.187 / 0.177, flown 76 % ->
# 78 %) and Rooms-v0 validation 1.5*10^6 + 400..1199 (0.917 / 0.051 / 0.031 -> 0.924 / 0.049 / 0.028). README.
layered_bands: true
layered_climb_cost: 0.5
# Session 40: the map path's horizontal speed command rises by at most 0.2 of max_speed a frame (it falls at
# once): where the path's first vertices moved beside a wall the command jumped (+0.01 to +0.75 in one frame,
# Rooms-v0 world 1.5*10^6 + 410), the copter tilted toward the wall, and most map-path contacts came at 0.39-0.40 m
# from it, inside the planned margin. Tuned on the same worlds (Corridor-v0 0.637 / 0.187 / 0.177 -> 0.647 /
# 0.103 / 0.250, flown 78 % -> 79 %; Rooms-v0 0.924 / 0.049 / 0.028 -> 0.924 / 0.035 / 0.041). README.
map_speed_rise: 0.2
# Session 41: never-observed cells out of the camera's view cone close the map path within 0.5 m of them
# (beyond the copter's own disc; before, they blocked only themselves, and the copter's 0.38 m body swept
# unobserved space beside a path that passed next to it: a third of the contacts of Rooms-v0 validation
# 1.5*10^6 + 2000..2999 were pillars beside the path, never in view; world 1.5*10^6 + 2826). Where only that
# growth closes the way, the copter turns in place toward the unobserved cell nearest the first point it
# closes, for at most 15 frames in a row, then flies the path as before. Tuned on Rooms-v0 validation
# 1.5*10^6 + 2000..2999 (0.911 / 0.053 / 0.036 -> 0.941 / 0.022 / 0.037, SPL 0.795 -> 0.823); confirmed on
# 1.5*10^6 + 400..1199 (0.924 / 0.035 / 0.041 -> 0.940 / 0.028 / 0.033); Corridor-v0 validation 0..299 0.647 /
# 0.103 / 0.250 -> 0.597 / 0.107 / 0.297, flown 79 % -> 78 %. README.
hidden_radius: 0.5
peek_frames: 15
