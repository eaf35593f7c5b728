"""Metric code on scripted episodes against hand-computed values."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from falter_gym.agents.metrics import (
    EpisodeResult,
    bootstrap_ci,
    iqm,
    iqm_ci,
    paired_successes,
    soft_spl,
    spl,
    summarise,
    surface_distance,
)
from falter_gym.envs.primitives import Kind, Primitives, body_gap


def episode(
    seed: int, success: bool, collision: bool, path: float, shortest: float, steps: int, final: float
) -> EpisodeResult:
    return EpisodeResult(
        seed=seed, success=success, collision=collision, timeout=not (success or collision), steps=steps, dt=1 / 15,
        path_length=path, shortest_path_length=shortest, start_distance=10.0, final_distance=final,
        min_clearance=0.5, trajectory=np.zeros((steps + 1, 3)),
    )  # fmt: skip


def test_spl_and_soft_spl_hand_computed() -> None:
    assert spl(True, 10.0, 12.5) == pytest.approx(0.8)
    assert spl(True, 10.0, 9.0) == pytest.approx(1.0)  # p < l (goal radius) counts as l
    assert spl(False, 10.0, 10.0) == 0.0
    # Half of the way done along a path 25 % longer than the shortest: 0.5 * 10 / 12.5.
    assert soft_spl(10.0, 5.0, 10.0, 12.5) == pytest.approx(0.4)
    assert soft_spl(10.0, 12.0, 10.0, 3.0) == 0.0  # moved away: no progress


def test_summary_of_scripted_episodes() -> None:
    eps = [
        episode(1, True, False, 12.5, 10.0, 150, 0.3),  # SPL 0.8, 10 s to goal
        episode(2, False, True, 4.0, 10.0, 40, 7.0),  # collision
        episode(3, False, False, 20.0, 10.0, 1500, 2.0),  # timeout
        episode(4, True, False, 10.0, 10.0, 75, 0.2),  # SPL 1.0, 5 s to goal
    ]
    s = summarise(eps, samples=500)
    assert s["success"]["mean"] == pytest.approx(0.5)
    assert s["collision"]["mean"] == pytest.approx(0.25)
    assert s["timeout"]["mean"] == pytest.approx(0.25)
    assert s["spl"]["mean"] == pytest.approx((0.8 + 1.0) / 4)
    assert s["time_to_goal"]["mean"] == pytest.approx(7.5)  # successful episodes only
    assert s["mean_speed"]["mean"] == pytest.approx(np.mean([12.5 / 10, 4.0 / (40 / 15), 20.0 / 100, 10.0 / 5]))
    assert s["soft_spl"]["mean"] == pytest.approx(np.mean([0.97 * 0.8, 0.3, 0.8 * 0.5, 0.98]))
    for m in ("success", "spl", "path_length"):
        assert s[m]["ci_low"] <= s[m]["mean"] <= s[m]["ci_high"]


def test_bootstrap_ci_is_degenerate_for_constant_and_drops_nan() -> None:
    assert bootstrap_ci([1.0, 1.0, 1.0]) == (1.0, 1.0, 1.0)
    mean, lo, hi = bootstrap_ci([0.0, 1.0, math.nan] * 20, samples=1000)
    assert mean == pytest.approx(0.5) and 0.3 < lo < 0.5 < hi < 0.7
    assert all(math.isnan(v) for v in bootstrap_ci([math.nan]))


def test_iqm_hand_computed() -> None:
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm(np.arange(1, 6)) == pytest.approx(3.0)  # 0.75 * 2 + 3 + 0.75 * 4 over 2.5
    assert iqm(np.array([0.0, 0.0, 1.0, 100.0])) == pytest.approx(0.5)  # the outlier is trimmed
    scores = np.array([[0.0, 1.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0]])
    value, lo, hi = iqm_ci(scores, samples=300)
    # Run means 0.5, 1.0, 0.5 -> weights 0.25, 1, 0.25 on the sorted 0.5, 0.5, 1.0: (0.125 + 0.5 + 0.25) / 1.5.
    assert value == pytest.approx(0.875 / 1.5) and lo <= value <= hi
    # Success rates 0.28, 0.36, 0.43 over 100 episodes each: about the middle run's, not the flattened
    # 0/1 outcomes' IQM (0.21, mostly zeros).
    rates = np.zeros((3, 100))
    for i, k in enumerate((28, 36, 43)):
        rates[i, :k] = 1.0
    assert iqm_ci(rates, samples=50)[0] == pytest.approx((0.25 * 0.28 + 0.36 + 0.25 * 0.43) / 1.5)
    assert iqm(rates) == pytest.approx(32 / 150)
    with pytest.raises(ValueError, match="runs, episodes"):
        iqm_ci(np.zeros(3))


def test_surface_distance_to_box_and_cylinder() -> None:
    prims = Primitives()
    prims.add_box((0.0, 0.0, 1.0), (1.0, 0.5, 1.0), Kind.BOX, 0.0, 0)
    prims.add_cylinder((5.0, 0.0, 1.5), 0.25, 1.5, Kind.PILLAR, 1)
    pts = np.array(
        [[2.0, 0.0, 1.0], [0.0, 1.5, 1.0], [2.0, 1.5, 1.0], [0.0, 0.0, 1.0], [5.0, 1.25, 1.0], [5.0, 0.0, 3.5]]
    )
    expected = [1.0, 1.0, math.hypot(1.0, 1.0), 0.0, 1.0, 0.5]
    np.testing.assert_allclose(surface_distance(pts, prims), expected, atol=1e-12)
    # A box rotated by 90 degrees swaps its half extents.
    rot = Primitives()
    rot.add_box((0.0, 0.0, 1.0), (1.0, 0.5, 1.0), Kind.BOX, math.pi / 2, 0)
    np.testing.assert_allclose(surface_distance(np.array([[0.0, 2.0, 1.0]]), rot), [1.0], atol=1e-12)
    np.testing.assert_allclose(surface_distance(pts[:1], prims, skip=(Kind.BOX,)), [2.75], atol=1e-12)


def test_paired_successes_hand_counted() -> None:
    """a = T T F F T, b = T F T F F: both in episode 0, only a in 1 and 4, only b in 2, neither in 3."""
    a, b = [True, True, False, False, True], [True, False, True, False, False]
    assert paired_successes(a, b) == {"both": 1, "only_a": 2, "only_b": 1, "neither": 1}
    assert paired_successes(b, a) == {"both": 1, "only_a": 1, "only_b": 2, "neither": 1}
    with pytest.raises(ValueError, match="equally long"):
        paired_successes(a, b[:4])


def test_body_gap_of_the_guard_cylinder_hand_computed() -> None:
    """The gap between an upright cylinder (radius 0.38 m, half height 0.125 m) and the nearest primitive:
    the larger of the horizontal and the vertical gap, below 0 exactly where the two overlap."""
    prims = Primitives()
    prims.add_box((0.0, 0.0, 1.0), (1.0, 0.5, 1.0), Kind.BOX, 0.0, 0)  # x -1..1, y -0.5..0.5, z 0..2
    prims.add_cylinder((5.0, 0.0, 1.5), 0.25, 1.5, Kind.PILLAR, 1)  # z 0..3
    pts = np.array(
        [
            [2.0, 0.0, 1.0],  # beside the box: 1.0 - 0.38
            [1.3, 0.9, 1.0],  # beside its corner: hypot(0.3, 0.4) - 0.38
            [0.0, 0.0, 2.2],  # above it: 0.2 - 0.125
            [0.0, 0.0, 2.1],  # the body's bottom 0.025 m into its top
            [5.5, 0.0, 1.0],  # 0.13 m into the pillar sideways, the body's whole 0.125 m vertically: the larger
            [5.0, 0.7, 3.1],  # beside the pillar, above its top: the horizontal gap 0.7 - 0.25 - 0.38 decides
        ]
    )
    np.testing.assert_allclose(body_gap(pts, prims, 0.38, 0.125), [0.62, 0.12, 0.075, -0.025, -0.125, 0.07], atol=1e-12)
    rot = Primitives()
    rot.add_box((0.0, 0.0, 1.0), (1.0, 0.5, 1.0), Kind.BOX, math.pi / 2, 0)  # x -0.5..0.5, y -1..1
    np.testing.assert_allclose(body_gap(np.array([[0.0, 1.5, 1.0], [0.9, 0.0, 1.0]]), rot, 0.38, 0.125), [0.12, 0.02])
    assert body_gap(pts[:2], Primitives(), 0.38, 0.125).tolist() == [math.inf, math.inf]
    # A point body: the larger axis gap, between the Euclidean distance / sqrt(2) and that distance.
    rng = np.random.default_rng(0)
    cloud = rng.uniform([-3.0, -3.0, -1.0], [8.0, 3.0, 4.0], size=(200, 3))
    gap, dist = body_gap(cloud, prims, 0.0, 0.0), surface_distance(cloud, prims)
    assert np.all(gap <= dist + 1e-12) and np.all(gap >= dist / math.sqrt(2.0) - 1e-12)


def test_learning_curves_draw_each_run_in_one_colour_in_every_panel(tmp_path: Path, monkeypatch) -> None:
    """An RL run (held-out success + training return) and an imitation run (action error a round): every
    line of a run has that run's colour, the two runs differ, and the data drawn is the files'."""
    import falter_gym.agents.compare as compare_mod

    rl, il = tmp_path / "ppo_run", tmp_path / "dagger_run"
    rl.mkdir()
    il.mkdir()
    np.savez(rl / "evaluations.npz", timesteps=np.array([100, 200]), successes=np.array([[1, 0], [1, 1]]))
    (rl / "progress.csv").write_text("time/total_timesteps,rollout/ep_rew_mean\n200,2.5\n100,1.0\n")
    (il / "imitation_log.json").write_text(json.dumps([{"round": 0, "val_error": 0.5}, {"round": 1, "val_error": 0.3}]))
    figures = []
    monkeypatch.setattr(compare_mod, "_save", lambda fig, path: figures.append(fig))
    assert compare_mod.plot_learning_curves([str(rl), str(il)], tmp_path / "curves.png")
    (fig,) = figures
    lines = {ax.get_title(): ax.lines for ax in fig.axes}
    success, ret, error = (
        lines[t] for t in ("held-out success rate", "training episode return", "imitation: held-out action MSE")
    )
    assert [ln.get_label() for ln in success + ret + error] == ["ppo_run", "ppo_run", "dagger_run"]
    np.testing.assert_allclose(success[0].get_ydata(), [0.5, 1.0])
    np.testing.assert_allclose(ret[0].get_xdata(), [100, 200])  # sorted by env step
    np.testing.assert_allclose(error[0].get_ydata(), [0.5, 0.3])
    assert success[0].get_color() == ret[0].get_color() != error[0].get_color()
    assert not compare_mod.plot_learning_curves([str(tmp_path / "empty")], tmp_path / "none.png")
