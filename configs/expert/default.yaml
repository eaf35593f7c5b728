# The tuned FALTER expert: the per-frame pipeline plus a 2.5D obstacle memory and map A* (planner: mapping).
# Every key is documented in falter_gym/baselines/expert.py (ExpertConfig).
base_rect_wh: [150, 50]
base_image_wh: [640, 480]
rect_margin: 1.3
far_levels: [3.0, 2.4, 1.9, 1.5]
min_blob_area: 0.002
kalman_sensor_var: 2.0
