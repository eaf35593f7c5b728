"""Pure planning algorithms of the FALTER thesis on numpy arrays (no pybullet, no gymnasium)."""

from falter_gym.planning.astar3d import (
    NodeGrid,
    astar_graph,
    free_nodes,
    layer_depths,
    node_grid,
    node_min_depth,
    node_points,
    plan_path_3d,
)
from falter_gym.planning.dead_reckoning import dead_reckon, dead_reckon_track
from falter_gym.planning.depth import binary_depth, clamp_depth
from falter_gym.planning.geometry import (
    camera_to_pixel,
    camera_to_pixels,
    in_image,
    pixel_ray,
    pixel_size,
    pixel_to_camera,
)
from falter_gym.planning.grid import (
    astar,
    inflate,
    line_of_sight,
    path_length,
    segment_cells,
    simplify_path,
)
from falter_gym.planning.interpolate import cubic_coefficients, cubic_interpolate
from falter_gym.planning.kalman import (
    KalmanState,
    filter_step,
    filter_track,
    init_state,
    predict,
    update,
)
from falter_gym.planning.layered import layered_astar, layered_cost
from falter_gym.planning.safe_area import (
    SafeArea,
    centre_start,
    find_safe_area,
    iter_spiral,
    naive_find_safe_area,
    scaled_rect_wh,
    spiral_index,
    spiral_offsets,
)

__all__ = [
    "KalmanState",
    "NodeGrid",
    "SafeArea",
    "astar",
    "astar_graph",
    "binary_depth",
    "camera_to_pixel",
    "camera_to_pixels",
    "centre_start",
    "clamp_depth",
    "cubic_coefficients",
    "cubic_interpolate",
    "dead_reckon",
    "dead_reckon_track",
    "filter_step",
    "filter_track",
    "find_safe_area",
    "free_nodes",
    "in_image",
    "inflate",
    "init_state",
    "iter_spiral",
    "layer_depths",
    "layered_astar",
    "layered_cost",
    "line_of_sight",
    "naive_find_safe_area",
    "node_grid",
    "node_min_depth",
    "node_points",
    "path_length",
    "pixel_ray",
    "pixel_size",
    "pixel_to_camera",
    "plan_path_3d",
    "predict",
    "scaled_rect_wh",
    "segment_cells",
    "simplify_path",
    "spiral_index",
    "spiral_offsets",
    "update",
]
