# The thesis's numbers (ch. 6.1, 7.1): the 64x48 beams upsampled to 640x480, a 150x50 px copter
# rectangle, free space required at 3.0 m only, no blob filter; the Kalman Q is not given in the thesis.
base_rect_wh: [150, 50]
base_image_wh: [640, 480]
planning_image_wh: [640, 480]
rect_margin: 1.0
far_levels: [3.0]
min_blob_area: 0.0
kalman_sensor_var: 1.0
# The thesis's planner had no memory between frames: the per-frame pipeline only.
planner: situational
