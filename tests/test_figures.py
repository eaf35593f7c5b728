"""`falter figures` (issue 7): deterministic thesis figures, fig. 8.4's dead-reckoning numbers, docs/thesis.md."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from falter_gym.cli import main
from falter_gym.figures.longterm import (
    THESIS_GOAL_PX,
    THESIS_MAP_M,
    THESIS_MAP_PX,
    THESIS_SAMPLE_S,
    THESIS_SPEED_MPS,
    THESIS_START_PX,
    VELOCITY_NOISE_STD_MPS,
    dead_reckoning_drift,
    long_term_route,
    map_range,
    px_to_metres,
    true_track,
)
from falter_gym.figures.registry import FIGURES, generate_figures, select
from falter_gym.figures.situational import KALMAN_Q_SWEEP_PX2

REPO = Path(__file__).resolve().parents[1]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: The subset the default test run regenerates (each well under a second).
FAST_SUBSET = (
    "fig6_2_spiral",
    "fig6_4_kalman",
    "fig6_8_6_9_astar",
    "fig7_5_7_6_sensor_clamping",
    "fig8_4_dead_reckoning",
)


@pytest.fixture(scope="module")
def route_track() -> np.ndarray:
    """Fig. 8.4's true flight: 1.5 m/s along fig. 8.3's route, sampled every 0.5 s [m]."""
    return true_track(long_term_route().path_m)


def test_fast_subset_is_deterministic_in_data_and_bytes(tmp_path):
    first = generate_figures(tmp_path / "a", FAST_SUBSET, seed=3)
    second = generate_figures(tmp_path / "b", FAST_SUBSET, seed=3)
    assert [r.name for r in first] == list(FAST_SUBSET)
    for a, b in zip(first, second):
        assert a.digest() == b.digest(), a.name
        data = a.path.read_bytes()
        assert data.startswith(PNG_SIGNATURE) and data == b.path.read_bytes(), a.name
    other_seed = generate_figures(tmp_path / "c", ["fig8_4_dead_reckoning"], seed=4)[0]
    assert other_seed.digest() != first[-1].digest()  # the seed reaches fig. 8.4's noise


def test_selection_by_prefix_and_bad_names(capsys, tmp_path):
    assert select(["fig8"]) == ["fig8_2_8_3_floor_map", "fig8_4_dead_reckoning"]
    assert select(None) == list(FIGURES)
    with pytest.raises(ValueError, match="unknown figure 'fig9'.*fig4_3_4_4_depth_binary"):
        select(["fig9"])
    assert main(["figures", "--out", str(tmp_path), "--only", "fig9"]) == 2
    assert "unknown figure" in capsys.readouterr().out
    assert main(["figures", "--list"]) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in FIGURES)


def test_cli_writes_the_pngs_and_prints_numbers(capsys, tmp_path):
    assert main(["figures", "--out", str(tmp_path), "--only", "fig4_6", "fig8_2"]) == 0
    out = capsys.readouterr().out
    for name in ("fig4_6_pixel_geometry", "fig8_2_8_3_floor_map"):
        assert (tmp_path / f"{name}.png").read_bytes().startswith(PNG_SIGNATURE)
    assert "pixel width at 640 px: 1.53 mm at 0.9 m" in out and "2 figures in" in out


def test_kalman_sweep_smooths_more_as_q_grows(tmp_path):
    (result,) = generate_figures(tmp_path, ["fig6_4_kalman"])
    jumps = [result.data[f"jump_rms_q{q:g}_px"] for q in KALMAN_Q_SWEEP_PX2]
    assert all(a > b for a, b in zip(jumps, jumps[1:])), jumps
    measured = result.data["measured_px"]
    assert np.array_equal(result.data["filtered_q0_px"], measured)  # Q = 0: no filter (ch. 6.1)
    assert np.ptp(measured[:, 0]) > 200  # the heading sweep makes the target jump


def test_planner_figures_plan_in_every_scene(tmp_path):
    targets, planner = generate_figures(tmp_path, ["fig6_3_targets", "fig6_12_6_13_planner"])
    assert (targets.data["n_tested"] > 1).all()  # every scene's centre is blocked: the spiral had to walk
    assert set(planner.data["modes"]) == {"plan"}
    for key in (k for k in planner.data if k.startswith("smooth_path_")):
        path = planner.data[key]
        assert np.allclose(path[0], 0.0) and path[-1, 0] == pytest.approx(3.0)  # camera -> 3 m layer
    fig = generate_figures(tmp_path, ["fig6_8"])[0]
    assert np.allclose(fig.data["path_px"][0], [319.5, 239.5])  # starts at the centre node (fig. 6.5)
    assert fig.data["free_nodes"][0].sum() >= fig.data["free_nodes"][-1].sum()  # freedom shrinks with depth


def test_sensor_figure_flags_far_beams_and_clamps(tmp_path):
    (result,) = generate_figures(tmp_path, ["fig7_5_7_6"])
    flagged, clamped = result.data["raw_flagged_m"], result.data["clamped_m"]
    assert flagged.shape == clamped.shape == (48, 64)
    assert 0.0 < result.data["share_flagged"] < 1.0 and (flagged <= 7.0).all()
    assert clamped.min() >= 0.9 and clamped.max() <= 3.0
    assert np.all(clamped[flagged == 0.0] == 3.0)  # nothing seen reads 3.0 m, never near


def test_map_range_and_the_thesis_map_frame():
    assert map_range(5.0, 0.0, 10.0, 100.0, 200.0) == pytest.approx(150.0)
    corners = px_to_metres(np.array([[0, 0], THESIS_MAP_PX]))
    assert np.allclose(corners, [[0.0, 0.0], THESIS_MAP_M])
    assert np.allclose(px_to_metres(np.array([THESIS_START_PX])), [[25.0, 50.0 * 10 / 480]])
    with pytest.raises(ValueError, match="empty input range"):
        map_range(1.0, 2.0, 2.0, 0.0, 1.0)


def test_long_term_route_joins_start_and_goal_through_doors():
    route = long_term_route()
    assert tuple(route.path_px[0]) == THESIS_START_PX and tuple(route.path_px[-1]) == THESIS_GOAL_PX
    cols, rows = route.path_px[:, 0].astype(int), route.path_px[:, 1].astype(int)
    assert not route.inflated[rows, cols].any()
    straight = float(np.linalg.norm(np.subtract(*px_to_metres(np.array([THESIS_GOAL_PX, THESIS_START_PX])))))
    assert route.length_m > straight + 1.0  # the walls force a detour


def test_dead_reckoning_with_exact_velocity_stays_on_the_true_path(route_track):
    drift = dead_reckoning_drift(route_track, n_seeds=2, noise_std=0.0)
    assert drift.error(drift.exact_m).max() < 1e-9
    assert drift.error(drift.noisy_m).max() < 1e-9  # zero noise: the noisy runs are exact too
    steps = np.linalg.norm(np.diff(route_track, axis=0), axis=1)
    arc = THESIS_SPEED_MPS * THESIS_SAMPLE_S  # 0.75 m of route per sample; chords cut the corners
    assert np.all(steps <= arc + 1e-9) and np.mean(np.isclose(steps, arc)) > 0.5


def test_dead_reckoning_error_grows_with_noisy_velocity(route_track):
    drift = dead_reckoning_drift(route_track, seed=0, n_seeds=20)
    per_seed = drift.quarter_rms(drift.noisy_m)  # (seeds, quarters)
    assert (per_seed[:, -1] > per_seed[:, 0]).mean() >= 0.9  # nearly every run ends worse than it started
    mean_q = per_seed.mean(axis=0)
    assert np.all(np.diff(mean_q) > 0), mean_q  # monotone growth over the flight (the "additive error")
    # A random walk: per-axis std sigma dt sqrt(N) after N steps, mean 2D error that times sqrt(pi / 2).
    n = len(route_track) - 1
    expected = VELOCITY_NOISE_STD_MPS * THESIS_SAMPLE_S * math.sqrt(n) * math.sqrt(math.pi / 2.0)
    final = drift.error(drift.noisy_m)[:, -1].mean()
    assert 0.6 * expected < final < 1.5 * expected
    thesis_err = drift.error(drift.thesis_m)
    assert thesis_err[-1] > 1.0 and drift.quarter_rms(drift.thesis_m)[-1] > drift.quarter_rms(drift.thesis_m)[0]


def test_dead_reckoning_rejects_bad_input(route_track):
    with pytest.raises(ValueError, match="track must be"):
        dead_reckoning_drift(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="n_seeds"):
        dead_reckoning_drift(route_track, n_seeds=0)
    with pytest.raises(ValueError, match="positive"):
        true_track(route_track, speed=0.0)


def test_every_figure_in_docs_thesis_is_made_by_falter_figures():
    text = (REPO / "docs" / "thesis.md").read_text(encoding="utf-8")
    shown = re.findall(r"\]\((?:\./)?figures/([\w.]+)\.png\)", text)
    assert shown, "docs/thesis.md shows no figure"
    assert set(shown) <= set(FIGURES), set(shown) - set(FIGURES)
    assert set(FIGURES) <= set(shown), set(FIGURES) - set(shown)  # and every figure is shown
    for name in shown:
        assert (REPO / "docs" / "figures" / f"{name}.png").is_file(), name
    for chapter in ("4.", "5", "6.1", "6.2", "6.3", "7.1", "8"):
        assert f"| {chapter}" in text, chapter


@pytest.mark.slow
def test_committed_figures_are_current(tmp_path):
    """All figures regenerate to the committed bytes (same matplotlib as the committer)."""
    for result in generate_figures(tmp_path):
        committed = REPO / "docs" / "figures" / result.path.name
        assert committed.read_bytes() == result.path.read_bytes(), result.name
