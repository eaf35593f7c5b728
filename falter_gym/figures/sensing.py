"""Figures of the depth sensor: the Kinect depth and binary images (thesis fig. 4.3, 4.4), the metric pixel
geometry (fig. 4.6, eq. 4.1/4.2) and the simulated sensor before/after clamping (fig. 7.5, 7.6)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from falter_gym.figures.output import FigureResult, new_figure, save_figure
from falter_gym.figures.scenes import SIM_BEAMS_WH, THESIS_PLANNING_WH, Pose, capture, cell_xy, scene_env
from falter_gym.planning import binary_depth, pixel_size, pixel_to_camera
from falter_gym.planning.depth import FAR_M, NEAR_M
from falter_gym.planning.geometry import KINECT_HFOV_DEG, KINECT_VFOV_DEG

KINECT_SCENE = Pose(*cell_xy(10, 6), yaw_deg=-20.0)
"""Lab pose of fig. 4.3/4.4: a box on the left, a hanging beam on the right."""
CLAMP_SCENE = Pose(*cell_xy(9, 5), yaw_deg=10.0)
"""Lab pose of fig. 7.5/7.6: a pillar and a box within 3 m, the far wall beyond 7 m."""
SENSOR_MAX_RANGE_M = 7.0
"""Nothing beyond this z-depth is seen; such beams are flagged 0 before clamping (ch. 7.1, fig. 7.3)."""
GEOMETRY_DEPTHS_M = np.linspace(NEAR_M, FAR_M, 22)
"""Depths at which fig. 4.6's pixel sizes are evaluated [m]: the working range 0.9-3.0 m."""
GEOMETRY_ROW_FRACTION = 0.5
"""Image row of fig. 4.6's back-projected scan line, as a fraction of the height (0.5 = optical axis)."""


def fig4_3_4_4_depth_binary(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 4.3/4.4: a 640x480 Kinect depth image (clamped to 0.9-3.0 m) and its binary image (ch. 4.3.6).

    The scene is fixed, so ``seed`` is unused (kept for the common signature).
    """
    width, height = THESIS_PLANNING_WH
    with scene_env(width=width, height=height) as env:
        _, depth, _ = capture(env, KINECT_SCENE)
    binary = binary_depth(depth)
    fig = new_figure(10.0, 3.8)
    ax_d, ax_b = fig.subplots(1, 2)
    im = ax_d.imshow(depth, cmap="gray", vmin=NEAR_M, vmax=FAR_M)
    ax_d.set_title("fig. 4.3: depth image (clamped) [m]")
    fig.colorbar(im, ax=ax_d, shrink=0.8, label="z-depth [m]")
    ax_b.imshow(binary, cmap="gray", vmin=0, vmax=255)
    ax_b.set_title("fig. 4.4: binary image (white 255 = obstacle < 3 m)")
    for ax in (ax_d, ax_b):
        ax.set_xlabel("column [px]")
        ax.set_ylabel("row [px]")
    path = save_figure(fig, out_dir / "fig4_3_4_4_depth_binary.png")
    obstacle_share = float((binary == 255).mean())
    return FigureResult(
        "fig4_3_4_4_depth_binary",
        path,
        {"depth_m": depth, "binary": binary, "obstacle_share": obstacle_share},
        f"{width}x{height} px depth image; {100 * obstacle_share:.1f} % of the pixels are obstacles within 3 m",
    )


def fig4_6_pixel_geometry(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 4.6 / eq. 4.1, 4.2: metric pixel size against depth, and a depth scan line back-projected to
    camera-frame (x, y) points: the Kinect measures the perpendicular (z-)depth, not the ray length."""
    width, height = THESIS_PLANNING_WH
    beams_w, beams_h = SIM_BEAMS_WH
    sizes = {
        "pixel_width_640_m": pixel_size(GEOMETRY_DEPTHS_M, KINECT_HFOV_DEG, width),
        "pixel_height_480_m": pixel_size(GEOMETRY_DEPTHS_M, KINECT_VFOV_DEG, height),
        "pixel_width_64_m": pixel_size(GEOMETRY_DEPTHS_M, KINECT_HFOV_DEG, beams_w),
        "pixel_height_48_m": pixel_size(GEOMETRY_DEPTHS_M, KINECT_VFOV_DEG, beams_h),
    }
    with scene_env(width=width, height=height) as env:
        _, depth, _ = capture(env, KINECT_SCENE)
    row = int(GEOMETRY_ROW_FRACTION * height)
    cols = np.arange(width)
    points = pixel_to_camera(cols, row, depth[row], width, height)
    fig = new_figure(11.0, 4.2)
    ax_s, ax_p = fig.subplots(1, 2)
    for key, style in zip(sizes, ("-", "--", "-", "--")):
        ax_s.plot(GEOMETRY_DEPTHS_M, 1000.0 * sizes[key], style, label=key.replace("_m", "").replace("_", " "))
    ax_s.set_xlabel("depth d [m]")
    ax_s.set_ylabel("metric pixel size [mm]")
    ax_s.set_yscale("log")
    ax_s.set_title("eq. 4.1/4.2: 2 d tan(fov/2) / n")
    ax_s.legend(fontsize=8)
    saturated = depth[row] >= FAR_M
    ax_p.scatter(points[~saturated, 1], points[~saturated, 0], s=2, c="k", label="obstacle (z-depth < 3 m)")
    ax_p.scatter(points[saturated, 1], points[saturated, 0], s=2, c="0.7", label="nothing within 3 m")
    half = math.radians(KINECT_HFOV_DEG) / 2.0
    edge = FAR_M * math.tan(half)
    ax_p.plot([edge, 0.0, -edge], [FAR_M, 0.0, FAR_M], "b-", lw=0.8, label="57 deg field of view")
    ax_p.axhline(NEAR_M, color="r", lw=0.8, ls=":", label="0.9 m (start of a path)")
    ax_p.set_xlabel("y (left) [m]")
    ax_p.set_ylabel("x (forward) [m]")
    ax_p.invert_xaxis()
    ax_p.set_aspect("equal")
    ax_p.set_title(f"fig. 4.6: row {row} back-projected (camera frame)")
    ax_p.legend(fontsize=7, loc="lower right")
    path = save_figure(fig, out_dir / "fig4_6_pixel_geometry.png")
    w09, w30 = sizes["pixel_width_640_m"][0], sizes["pixel_width_640_m"][-1]
    return FigureResult(
        "fig4_6_pixel_geometry",
        path,
        {"depths_m": GEOMETRY_DEPTHS_M, **sizes, "scanline_points_m": points},
        f"pixel width at 640 px: {1000 * w09:.2f} mm at 0.9 m, {1000 * w30:.2f} mm at 3.0 m",
    )


def fig7_5_7_6_sensor_clamping(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 7.5/7.6: the 3072-beam (64x48) simulated sensor before (beyond 7 m flagged 0) and after
    clamping to [0.9, 3.0] m (ch. 7.1). Reads the sensor's unclamped frame, ``DepthSensor.raw()``."""
    beams_w, beams_h = SIM_BEAMS_WH
    with scene_env(width=beams_w, height=beams_h) as env:
        raw, clamped, _ = capture(env, CLAMP_SCENE)
    flagged = np.where(raw <= SENSOR_MAX_RANGE_M, raw, 0.0)
    fig = new_figure(10.0, 3.8)
    ax_r, ax_c = fig.subplots(1, 2)
    im_r = ax_r.imshow(flagged, cmap="viridis", vmin=0.0, vmax=SENSOR_MAX_RANGE_M)
    ax_r.set_title("fig. 7.5: before processing (> 7 m flagged 0)")
    fig.colorbar(im_r, ax=ax_r, shrink=0.8, label="z-depth [m]")
    im_c = ax_c.imshow(clamped, cmap="viridis", vmin=0.0, vmax=SENSOR_MAX_RANGE_M)
    ax_c.set_title("fig. 7.6: after clamping to [0.9, 3.0] m")
    fig.colorbar(im_c, ax=ax_c, shrink=0.8, label="z-depth [m]")
    for ax in (ax_r, ax_c):
        ax.set_xlabel("beam column")
        ax.set_ylabel("beam row")
    path = save_figure(fig, out_dir / "fig7_5_7_6_sensor_clamping.png")
    shares = {
        "share_flagged": float((flagged == 0.0).mean()),
        "share_clamped_far": float((clamped >= FAR_M).mean()),
        "share_clamped_near": float((clamped <= NEAR_M).mean()),
    }
    return FigureResult(
        "fig7_5_7_6_sensor_clamping",
        path,
        {"raw_flagged_m": flagged, "clamped_m": clamped, **shares},
        f"{beams_w * beams_h} beams: {100 * shares['share_flagged']:.1f} % beyond 7 m (flagged 0), "
        f"{100 * shares['share_clamped_far']:.1f} % read 3.0 m after clamping",
    )
