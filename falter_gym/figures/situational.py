"""Figures of the situational planner (thesis ch. 6): the spiral scan (fig. 6.2), targets in several scenes
(fig. 6.3), the Kalman filter with a sweep of Q (fig. 6.4), the A* node grid and path (fig. 6.8, 6.9), the
cubic interpolation (fig. 6.10, 6.11) and the planner's reaction to scenes with a 3D view (fig. 6.12, 6.13).

All run the thesis's numbers: the 64x48 simulated beams upsampled to 640x480 and a 150x50 px copter
rectangle (the ``thesis`` expert preset); the per-frame pipeline is :meth:`FalterExpert.plan`.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Rectangle

from falter_gym.baselines import FalterExpert
from falter_gym.baselines.expert import ExpertMemory, PlanResult
from falter_gym.envs.falter_env import FalterEnv
from falter_gym.figures.output import FigureResult, new_figure, save_figure
from falter_gym.figures.scenes import SIM_BEAMS_WH, THESIS_PLANNING_WH, Pose, capture, cell_xy, scene_env
from falter_gym.planning import (
    binary_depth,
    camera_to_pixels,
    centre_start,
    filter_track,
    find_safe_area,
    free_nodes,
    iter_spiral,
    layer_depths,
    node_grid,
    node_min_depth,
    pixel_to_camera,
    scaled_rect_wh,
    spiral_offsets,
)
from falter_gym.planning.depth import FAR_M, NEAR_M
from falter_gym.planning.safe_area import THESIS_RECT_WH

EXPERT_PRESET = "thesis"
"""Expert preset with the thesis's numbers (configs/expert/thesis.yaml)."""
SPIRAL_SCENE = Pose(*cell_xy(9, 4), yaw_deg=0.0)
"""Fig. 6.2: a pillar straight ahead blocks the image centre, so the spiral has to walk."""
SPIRAL_LEGEND_POINTS = 25
"""Numbered spiral points in fig. 6.2's scheme panel (a 5x5 square)."""
TARGET_SCENES: tuple[tuple[str, Pose], ...] = (
    ("pillar ahead", Pose(*cell_xy(9, 4), yaw_deg=0.0)),
    ("box and low obstacle", Pose(*cell_xy(10, 6), yaw_deg=-20.0)),
    ("pillar and box", Pose(*cell_xy(8, 3), yaw_deg=-5.0)),
    ("boxes and pillar", Pose(*cell_xy(10, 22), yaw_deg=5.0)),
)
"""Lab poses of fig. 6.3 and 6.12 (name, pose)."""
KALMAN_POSE = Pose(*cell_xy(9, 5), yaw_deg=0.0)
"""Fig. 6.4: the copter hovers here and sweeps its heading, so the safe area jumps between obstacles."""
KALMAN_FRAMES = 60
"""Frames of the fig. 6.4 sequence (4 s at the Kinect's 15 depth frames per second)."""
KALMAN_YAW_AMPLITUDE_DEG = 25.0
"""Heading sweep of the fig. 6.4 sequence, +/- this [deg], one full period."""
KALMAN_PROCESS_VAR_PX2 = 400.0
"""Textbook process noise of the target random walk at 640x480 [px^2 per frame] (the expert's 4 px^2 at
64x48, scaled by (640/64)^2)."""
KALMAN_Q_SWEEP_PX2 = (0.0, 400.0, 4000.0, 40000.0)
"""The thesis's sensor variance Q swept in fig. 6.4 [px^2 at 640x480]: 0 = no filter (ch. 6.1)."""
KALMAN_SHOWN_Q_PX2 = 4000.0
"""Q of fig. 6.4's image panel [px^2 at 640x480], one of :data:`KALMAN_Q_SWEEP_PX2`."""
KALMAN_REACH_FRAMES = 5
"""Frames after the jump whose filtered targets fig. 6.4's image panel draws (the thesis's red rectangles)."""
GRID_SCENE = Pose(*cell_xy(9, 4), yaw_deg=0.0)
"""Fig. 6.8-6.11 and 6.13: a pillar ahead; the path passes it on the right, over several nodes."""
APPROACH_FRAMES = 6
"""Fig. 6.12: frames the planner runs (with its memory) while turning into each scene, so the Kalman
filter has a history and the filtered target (green) can differ from the spiral's (yellow)."""
APPROACH_YAW_DEG = 15.0
"""Fig. 6.12: the turn into each scene [deg], from ``yaw + APPROACH_YAW_DEG`` to ``yaw``."""
CLOUD_STRIDE = 2
"""Fig. 6.13 draws every CLOUD_STRIDE-th beam of the 64x48 obstacle point cloud."""


def _expert(env: FalterEnv) -> FalterExpert:
    """The thesis-preset expert for a scene env."""
    return FalterExpert.from_env(env, EXPERT_PRESET)


def _planning_depth(depth_m: np.ndarray) -> np.ndarray:
    """64x48 beams upsampled to the thesis's 640x480 planning image, as the ``thesis`` expert does [m]."""
    return cv2.resize(depth_m.astype(np.float32), THESIS_PLANNING_WH, interpolation=cv2.INTER_NEAREST)


def _scene_plan(env: FalterEnv, expert: FalterExpert, pose: Pose) -> tuple[np.ndarray, PlanResult, np.ndarray]:
    """Clamped 64x48 depth [m], the expert's fresh-memory plan and the 640x480 planning depth at ``pose``."""
    _, depth, obs = capture(env, pose)
    result = expert.plan(obs["depth"], obs["state"], ExpertMemory())
    return depth, result, _planning_depth(depth)


def _approach_plan(env: FalterEnv, expert: FalterExpert, pose: Pose) -> tuple[np.ndarray, PlanResult]:
    """Clamped 64x48 depth [m] and the expert's plan at ``pose`` after turning into it over
    :data:`APPROACH_FRAMES` frames with one memory (spiral end point, Kalman state)."""
    memory = ExpertMemory()
    depth, result = np.empty(0), None
    for k in range(APPROACH_FRAMES):
        yaw = pose.yaw_deg + APPROACH_YAW_DEG * (1.0 - k / max(APPROACH_FRAMES - 1, 1))
        _, depth, obs = capture(env, Pose(pose.x, pose.y, yaw, pose.z))
        result = expert.plan(obs["depth"], obs["state"], memory)
    assert result is not None
    return depth, result


def _path_pixels(path_m: np.ndarray) -> np.ndarray:
    """Image pixels ``(K, 2)`` [px at 640x480] of the camera-frame path points at or beyond 0.9 m (the
    stretch from the camera to the first node would project off the image)."""
    ahead = path_m[path_m[:, 0] >= NEAR_M - 1e-9]
    return camera_to_pixels(ahead, *THESIS_PLANNING_WH)


def _draw_rect(
    ax: Axes, rect: tuple[float, float, float, float], color: str, label: str | None = None, lw: float = 2.0
) -> None:
    """Outline ``(x0, y0, w, h)`` [px] on an image axis (line width ``lw`` [pt])."""
    x0, y0, w, h = rect
    ax.add_patch(Rectangle((x0 - 0.5, y0 - 0.5), w, h, fill=False, ec=color, lw=lw, label=label))


def _centred_rect(centre: tuple[float, float], wh: tuple[int, int]) -> tuple[float, float, float, float]:
    """``(x0, y0, w, h)`` [px] of a ``wh`` rectangle centred at ``centre`` (safe_area's convention)."""
    w, h = wh
    return (round(centre[0]) - w // 2, round(centre[1]) - h // 2, w, h)


def fig6_2_spiral(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 6.2: the spiral loop's order, and its walk on a 64x48 binary image until the first free 15x5 px
    rectangle (the thesis's 150x50 px at 640x480, scaled)."""
    beams_w, beams_h = SIM_BEAMS_WH
    rect_wh = scaled_rect_wh((beams_w, beams_h))
    with scene_env() as env:
        _, depth, _ = capture(env, SPIRAL_SCENE)
    binary = binary_depth(depth)
    start = centre_start((beams_w, beams_h), rect_wh)
    area = find_safe_area(binary, rect_wh, start)
    if area is None:
        raise RuntimeError("fig. 6.2 scene has no free rectangle; the lab map changed")
    walk = np.array([p for _, p in zip(range(area.n_tested), iter_spiral(start))])
    scheme = spiral_offsets(SPIRAL_LEGEND_POINTS)
    fig = new_figure(11.0, 4.2)
    ax_o, ax_w = fig.subplots(1, 2, width_ratios=(1, 1.6))
    ax_o.plot(scheme[:, 0], scheme[:, 1], "-o", color="tab:blue", ms=4)
    for k, (dx, dy) in enumerate(scheme):
        ax_o.annotate(str(k), (dx, dy), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax_o.invert_yaxis()
    ax_o.set_aspect("equal")
    ax_o.set_title("spiral order (right, down, left, up)")
    ax_o.set_xlabel("dx [steps]")
    ax_o.set_ylabel("dy [steps]")
    ax_w.imshow(binary, cmap="gray", vmin=0, vmax=255)
    ax_w.plot(walk[:, 0], walk[:, 1], "-", color="tab:orange", lw=0.8, label=f"{area.n_tested} candidates tested")
    ax_w.plot(*start, "c+", ms=12, mew=2, label="start (image centre)")
    _draw_rect(ax_w, area.rect, "lime", "first free rectangle")
    ax_w.set_xlim(-0.5, beams_w - 0.5)
    ax_w.set_ylim(beams_h - 0.5, -0.5)
    ax_w.set_title(f"fig. 6.2: spiral walk, {rect_wh[0]}x{rect_wh[1]} px copter at {beams_w}x{beams_h}")
    ax_w.legend(fontsize=7, loc="lower left")
    path = save_figure(fig, out_dir / "fig6_2_spiral.png")
    return FigureResult(
        "fig6_2_spiral",
        path,
        {"binary": binary, "walk_px": walk, "rect": np.array(area.rect), "n_tested": area.n_tested},
        f"spiral tested {area.n_tested} candidates; free rectangle at {area.rect}",
    )


def fig6_3_targets(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 6.3: the spiral's target (first free 150x50 px rectangle from the centre) in several scenes."""
    width, height = THESIS_PLANNING_WH
    fig = new_figure(12.0, 8.0)
    axes = fig.subplots(2, 2).ravel()
    rects, tested = [], []
    with scene_env() as env:
        for ax, (name, pose) in zip(axes, TARGET_SCENES):
            _, depth, _ = capture(env, pose)
            binary = binary_depth(_planning_depth(depth))
            start = centre_start((width, height), THESIS_RECT_WH)
            area = find_safe_area(binary, THESIS_RECT_WH, start)
            ax.imshow(binary, cmap="gray", vmin=0, vmax=255)
            ax.plot(*start, "c+", ms=14, mew=2)
            if area is not None:
                _draw_rect(ax, area.rect, "red")
                rects.append(area.rect)
                tested.append(area.n_tested)
            else:
                rects.append((-1, -1, 0, 0))
                tested.append(0)
            ax.set_title(f"{name}: {tested[-1]} candidates", fontsize=10)
            ax.set_axis_off()
    fig.suptitle("fig. 6.3: target (red, 150x50 px) found by the spiral from the centre (cyan)")
    path = save_figure(fig, out_dir / "fig6_3_targets.png")
    return FigureResult(
        "fig6_3_targets",
        path,
        {"rects": np.array(rects), "n_tested": np.array(tested)},
        "targets: " + ", ".join(f"{n} {r}" for (n, _), r in zip(TARGET_SCENES, rects)),
    )


def kalman_measurements() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fig. 6.4's sequence: headings ``(N,)`` [deg], the spiral's target per frame ``(N, 2)`` [px at 640x480]
    (each frame's spiral started at the previous frame's end point, ch. 6.1; NaN where nothing was free)
    and the clamped 64x48 depth frames ``(N, 48, 64)`` [m]."""
    frames = np.arange(KALMAN_FRAMES)
    yaws = KALMAN_YAW_AMPLITUDE_DEG * np.sin(2.0 * math.pi * frames / KALMAN_FRAMES)
    width, height = THESIS_PLANNING_WH
    start: tuple[float, float] = centre_start((width, height), THESIS_RECT_WH)
    targets = np.full((KALMAN_FRAMES, 2), np.nan)
    depths = np.empty((KALMAN_FRAMES, SIM_BEAMS_WH[1], SIM_BEAMS_WH[0]))
    with scene_env() as env:
        for k, yaw in enumerate(yaws):
            pose = Pose(KALMAN_POSE.x, KALMAN_POSE.y, float(yaw), KALMAN_POSE.z)
            _, depth, _ = capture(env, pose)
            depths[k] = depth
            area = find_safe_area(binary_depth(_planning_depth(depth)), THESIS_RECT_WH, start)
            if area is not None:
                targets[k] = area.centre
                start = area.end
    return yaws, targets, depths


def fig6_4_kalman(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 6.4: the target before and after the Kalman filter for a sweep of the thesis's sensor variance Q,
    while the copter sweeps its heading; frame-to-frame jumps shrink as Q grows."""
    yaws, measured, depths = kalman_measurements()
    filtered = {q: filter_track(measured, q, KALMAN_PROCESS_VAR_PX2) for q in KALMAN_Q_SWEEP_PX2}
    jumps = {q: float(np.sqrt(np.nanmean(np.sum(np.diff(f, axis=0) ** 2, axis=1)))) for q, f in filtered.items()}
    fig = new_figure(15.0, 4.5)
    ax_t, ax_y, ax_f = fig.subplots(1, 3, width_ratios=(1.6, 0.8, 1.2))
    frames = np.arange(len(measured))
    ax_t.plot(frames, measured[:, 0], "o", color="gold", ms=4, label="spiral target (before filter)")
    for q, f in filtered.items():
        ax_t.plot(frames, f[:, 0], "-", lw=1.4, label=f"Q = {q:g} px^2 (jump RMS {jumps[q]:.0f} px)")
    ax_t.set_xlabel("frame (15 per second)")
    ax_t.set_ylabel("target column [px at 640x480]")
    ax_t.set_title("fig. 6.4: target before/after the Kalman filter")
    ax_t.legend(fontsize=7)
    ax_y.plot(frames, yaws, "k-")
    ax_y.set_xlabel("frame")
    ax_y.set_ylabel("heading [deg]")
    ax_y.set_title("heading sweep of the copter")
    # The thesis's own view: the frame after the largest jump, before (yellow) and after (green) the filter,
    # and how the filtered target reaches the new one over the next frames (red).
    steps = np.linalg.norm(np.diff(measured, axis=0), axis=1)
    jump = int(np.nanargmax(steps)) + 1
    shown = filtered[KALMAN_SHOWN_Q_PX2]
    ax_f.imshow(binary_depth(_planning_depth(depths[jump])), cmap="gray", vmin=0, vmax=255)
    for later in shown[jump + 1 : jump + 1 + KALMAN_REACH_FRAMES]:
        _draw_rect(ax_f, _centred_rect(later, THESIS_RECT_WH), "red", lw=1.0)
    _draw_rect(ax_f, _centred_rect(measured[jump], THESIS_RECT_WH), "gold")
    _draw_rect(ax_f, _centred_rect(shown[jump], THESIS_RECT_WH), "lime")
    ax_f.set_title(
        f"frame {jump}: before (yellow), after Q = {KALMAN_SHOWN_Q_PX2:g} (green), reaching (red)", fontsize=8
    )
    ax_f.set_axis_off()
    path = save_figure(fig, out_dir / "fig6_4_kalman.png")
    data: dict[str, object] = {"yaw_deg": yaws, "measured_px": measured}
    data.update({f"filtered_q{q:g}_px": f for q, f in filtered.items()})
    data.update({f"jump_rms_q{q:g}_px": j for q, j in jumps.items()})
    return FigureResult(
        "fig6_4_kalman",
        path,
        data,
        "frame-to-frame target jump RMS [px]: " + ", ".join(f"Q={q:g}: {j:.1f}" for q, j in jumps.items()),
    )


def fig6_8_6_9_astar(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 6.8/6.9: the copter-sized node grid (free/blocked at the 3 m layer) over the binary image, and
    the A* path through the node layers from the centre node at 0.9 m to the target node at 3.0 m."""
    with scene_env() as env:
        expert = _expert(env)
        _, result, depth = _scene_plan(env, expert, GRID_SCENE)
    cfg = expert.cfg
    far = result.far if result.far is not None else FAR_M
    rect_wh = expert.rect_wh(far)
    grid = node_grid(THESIS_PLANNING_WH, rect_wh)
    depths = layer_depths(NEAR_M, far, cfg.layer_spacing)
    free = free_nodes(node_min_depth(depth, grid, far, NEAR_M), depths, cfg.astar_margin)
    if result.path is None:
        raise RuntimeError(f"fig. 6.8 scene gave no path (mode {result.mode}); the lab map changed")
    nodes = result.path[1:]  # the expert prepends the camera itself
    uv = _path_pixels(nodes)
    fig = new_figure(12.0, 4.6)
    ax_g, ax_p = fig.subplots(1, 2, width_ratios=(1.3, 1))
    ax_g.imshow(result.binary, cmap="gray", vmin=0, vmax=255)
    for iy, y0 in enumerate(grid.y0):
        for ix, x0 in enumerate(grid.x0):
            ok = bool(free[-1, iy, ix])
            ax_g.add_patch(
                Rectangle((x0, y0), *rect_wh, fill=True, alpha=0.25, fc="lime" if ok else "red", ec="k", lw=0.5)
            )
    ax_g.plot(uv[:, 0], uv[:, 1], "-o", color="tab:blue", ms=5, label="A* path nodes")
    if result.filtered_px is not None:
        ax_g.plot(*result.filtered_px, "y*", ms=14, label="target")
    ax_g.set_title("fig. 6.8: node grid at the 3 m layer (green free, red blocked)")
    ax_g.legend(fontsize=7, loc="lower left")
    ax_g.set_axis_off()
    layer = np.searchsorted(depths, nodes[:, 0] - 1e-9)
    ax_p.plot(nodes[:, 1], nodes[:, 0], "-o", color="tab:blue")
    for node, k in zip(nodes, layer):
        ax_p.annotate(f"L{k}", (node[1], node[0]), textcoords="offset points", xytext=(5, -3), fontsize=7)
    ax_p.invert_xaxis()
    ax_p.set_xlabel("y (left) [m]")
    ax_p.set_ylabel("x (forward) [m]")
    ax_p.set_title(f"fig. 6.9: path over {len(depths)} depth layers")
    ax_p.grid(True, lw=0.3)
    path = save_figure(fig, out_dir / "fig6_8_6_9_astar.png")
    return FigureResult(
        "fig6_8_6_9_astar",
        path,
        {"free_nodes": free, "path_m": nodes, "path_px": uv, "layers_m": depths},
        f"node grid {len(grid.x0)}x{len(grid.y0)} x {len(depths)} layers, "
        f"{int(free[-1].sum())} free at {far:.1f} m; path of {len(nodes)} nodes",
    )


def fig6_10_6_11_cubic(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 6.10/6.11: eq. 6.4's cubic interpolation (10 points per segment) of the fig. 6.9 path, seen
    from above and from the side."""
    with scene_env() as env:
        expert = _expert(env)
        _, result, _ = _scene_plan(env, expert, GRID_SCENE)
    if result.path is None or result.smooth_path is None:
        raise RuntimeError(f"fig. 6.10 scene gave no path (mode {result.mode}); the lab map changed")
    coarse, smooth = result.path, result.smooth_path
    fig = new_figure(11.0, 4.2)
    ax_top, ax_side = fig.subplots(1, 2)
    for ax, (i, j, xl, yl) in zip(
        (ax_top, ax_side), ((1, 0, "y (left) [m]", "x (forward) [m]"), (0, 2, "x (forward) [m]", "z (up) [m]"))
    ):
        ax.plot(coarse[:, i], coarse[:, j], "o--", color="tab:blue", label="A* nodes (and camera)")
        ax.plot(smooth[:, i], smooth[:, j], "-", color="red", lw=1.5, label="eq. 6.4, 10 points per segment")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    ax_top.invert_xaxis()
    ax_top.set_title("fig. 6.10/6.11: path from above")
    ax_side.set_title("from the side")
    path = save_figure(fig, out_dir / "fig6_10_6_11_cubic.png")
    return FigureResult(
        "fig6_10_6_11_cubic",
        path,
        {"path_m": coarse, "smooth_m": smooth},
        f"{len(coarse)} path points -> {len(smooth)} interpolated points",
    )


def fig6_12_6_13_planner(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 6.12/6.13: the thesis-preset planner's reaction to several scenes (spiral target yellow,
    filtered target green, path red, drawn on the depth image) and a 3D view of one path with the obstacle
    points it avoids."""
    results: list[tuple[str, np.ndarray, PlanResult]] = []
    with scene_env() as env:
        expert = _expert(env)
        for name, pose in TARGET_SCENES:
            depth, result = _approach_plan(env, expert, pose)
            results.append((name, depth, result))
        cloud_depth, grid_result, _ = _scene_plan(env, expert, GRID_SCENE)
    fig = new_figure(14.0, 8.0)
    sub = fig.subfigures(1, 2, width_ratios=(1.5, 1))
    axes = sub[0].subplots(2, 2).ravel()
    rect_wh = expert.rect_wh(FAR_M)
    paths_px = []
    for ax, (name, depth, result) in zip(axes, results):
        ax.imshow(_planning_depth(depth), cmap="gray", vmin=NEAR_M, vmax=FAR_M)
        ax.set_xlim(-0.5, THESIS_PLANNING_WH[0] - 0.5)
        ax.set_ylim(THESIS_PLANNING_WH[1] - 0.5, -0.5)
        if result.target_px is not None:
            _draw_rect(ax, _centred_rect(result.target_px, rect_wh), "gold")
        if result.filtered_px is not None:
            _draw_rect(ax, _centred_rect(result.filtered_px, rect_wh), "lime")
        if result.smooth_path is not None:
            uv = _path_pixels(result.smooth_path)
            ax.plot(uv[:, 0], uv[:, 1], "r-", lw=2)
            paths_px.append(uv)
        ax.set_title(f"{name} ({result.mode})", fontsize=10)
        ax.set_axis_off()
    sub[0].suptitle("fig. 6.12: spiral target (yellow), Kalman-filtered target (green), path (red)")
    ax3 = sub[1].add_subplot(projection="3d")
    beams_w, beams_h = SIM_BEAMS_WH
    uu, vv = np.meshgrid(np.arange(beams_w), np.arange(beams_h))
    near = cloud_depth < FAR_M
    cloud = pixel_to_camera(uu[near], vv[near], cloud_depth[near], beams_w, beams_h)[::CLOUD_STRIDE]
    ax3.scatter(cloud[:, 0], cloud[:, 1], cloud[:, 2], s=2, c="0.5", label="obstacle points")
    if grid_result.path is not None and grid_result.smooth_path is not None:
        p, s = grid_result.path, grid_result.smooth_path
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], "o", color="tab:blue", label="A* nodes")
        ax3.plot(s[:, 0], s[:, 1], s[:, 2], "r-", lw=2, label="interpolated path")
    ax3.set_xlabel("x forward [m]")
    ax3.set_ylabel("y left [m]")
    ax3.set_zlabel("z up [m]")
    ax3.view_init(elev=20.0, azim=-150.0)
    ax3.legend(fontsize=7)
    sub[1].suptitle("fig. 6.13: a path in 3D (camera frame)")
    path = save_figure(fig, out_dir / "fig6_12_6_13_planner.png")
    modes = [r.mode for _, _, r in results]
    data: dict[str, object] = {"modes": np.array(modes), "cloud_m": cloud}
    for k, (_, _, r) in enumerate(results):
        if r.smooth_path is not None:
            data[f"smooth_path_{k}_m"] = r.smooth_path
    return FigureResult("fig6_12_6_13_planner", path, data, "planner modes: " + ", ".join(modes))
