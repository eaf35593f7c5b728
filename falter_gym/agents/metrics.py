"""Episode metrics of DESIGN.md and their confidence intervals.

Per episode: success, collision, timeout, SPL = S * l / max(p, l) (Anderson et al. 2018), Soft-SPL =
(1 - d_T / d_0) * l / max(p, l) (Datta et al. 2020, d = remaining route distance to the goal), path
length p [m], time to goal [s] (successful episodes), mean speed [m/s] and minimum clearance [m]
(closest approach of the copter's centre to any surface: walls, floor, ceiling, clutter). Over episodes: means with
percentile-bootstrap 95 % confidence intervals; over training seeds: the interquartile mean (IQM) with
stratified-bootstrap intervals (Agarwal et al. 2021; written with numpy because ``rliable`` pulls in
pandas < 3, arch and seaborn).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from falter_gym.envs.primitives import Kind, Primitives, primitive_distances

#: Metrics summarised per policy, in table order, with their units.
METRICS: dict[str, str] = {
    "success": "",
    "collision": "",
    "timeout": "",
    "spl": "",
    "soft_spl": "",
    "path_length": "m",
    "time_to_goal": "s",
    "mean_speed": "m/s",
    "min_clearance": "m",
}


@dataclass
class EpisodeResult:
    """One evaluated episode (trajectory in the world frame [m], one row per step, start included)."""

    seed: int
    success: bool
    collision: bool
    timeout: bool
    steps: int
    dt: float
    path_length: float
    shortest_path_length: float
    start_distance: float
    final_distance: float
    min_clearance: float
    trajectory: np.ndarray = field(repr=False)

    @property
    def spl(self) -> float:
        return spl(self.success, self.shortest_path_length, self.path_length)

    @property
    def soft_spl(self) -> float:
        return soft_spl(self.start_distance, self.final_distance, self.shortest_path_length, self.path_length)

    @property
    def time_to_goal(self) -> float:
        return self.steps * self.dt if self.success else math.nan

    @property
    def mean_speed(self) -> float:
        return self.path_length / (self.steps * self.dt) if self.steps else 0.0

    def metric(self, name: str) -> float:
        if name not in METRICS:
            raise KeyError(f"unknown metric {name!r}; allowed: {', '.join(METRICS)}")
        return float(getattr(self, name))

    def to_json(self, trajectory: bool = True) -> dict:
        """The fields and every metric of :data:`METRICS` (undefined ones null); the trajectory rounded to
        1 mm, or left out with ``trajectory=False``."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "trajectory"}
        if trajectory:
            d["trajectory"] = np.round(self.trajectory, 3).tolist()
        for m in METRICS:
            v = self.metric(m)
            d[m] = v if math.isfinite(v) else None
        return d


def spl(success: bool, shortest: float, path: float) -> float:
    """Success weighted by path length: ``S * l / max(p, l)`` with ``l`` shortest and ``p`` flown [m]."""
    if shortest <= 0.0:
        return float(success)
    return float(success) * shortest / max(path, shortest)


def soft_spl(start_distance: float, final_distance: float, shortest: float, path: float) -> float:
    """``(1 - d_T / d_0) * l / max(p, l)``, progress clipped to [0, 1]; distances to the goal [m]."""
    progress = 1.0 - final_distance / start_distance if start_distance > 0 else 1.0
    progress = min(1.0, max(0.0, progress))
    return progress * (shortest / max(path, shortest) if shortest > 0 else 1.0)


def surface_distance(points: np.ndarray, prims: Primitives, skip: Sequence[Kind] = ()) -> np.ndarray:
    """Distance [m] from each point ``(T, 3)`` to the nearest surface of the primitives (boxes rotated
    about z, upright cylinders), leaving out the kinds in ``skip``; 0 inside a primitive."""
    box_d, cyl_d = primitive_distances(points, prims)
    keep_box = np.array([k not in skip for k in prims.box_kinds], dtype=bool)
    keep_cyl = np.array([k not in skip for k in prims.cylinder_kinds], dtype=bool)
    every = np.hstack([box_d[:, keep_box], cyl_d[:, keep_cyl]])
    return every.min(axis=1) if every.shape[1] else np.full(len(box_d), np.inf)


def bootstrap_ci(
    values: Sequence[float], samples: int = 2000, level: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """Mean and percentile-bootstrap confidence interval over episodes; NaNs (undefined) are dropped."""
    x = np.asarray([v for v in values if not math.isnan(v)], dtype=float)
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(samples, len(x)))].mean(axis=1)
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [alpha, 1.0 - alpha])
    return float(x.mean()), float(lo), float(hi)


def iqm(values: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50 % of the values (flattened)."""
    x = np.sort(np.asarray(values, dtype=float).reshape(-1))
    n = len(x)
    if n == 0:
        return math.nan
    lo, hi = n / 4.0, 3.0 * n / 4.0
    # Fractional weights at the quartile boundaries, so every n gives exactly the middle half.
    idx = np.arange(n)
    w = np.clip(np.minimum(idx + 1, hi) - np.maximum(idx, lo), 0.0, 1.0)
    return float((w * x).sum() / w.sum())


def iqm_ci(scores: np.ndarray, samples: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """IQM over training runs of each run's mean score (a ``(runs, episodes)`` matrix: one task, each run
    scored by its mean over the episodes, as rliable scores a run per task), with a stratified bootstrap CI:
    runs are resampled, and each resampled run's episodes are resampled within it. Per-run means, not the
    flattened matrix: the middle half of many 0/1 episode outcomes is mostly zeros or ones."""
    s = np.asarray(scores, dtype=float)
    if s.ndim != 2 or s.size == 0:
        raise ValueError(f"scores must be a non-empty (runs, episodes) matrix, got shape {s.shape}")
    rng = np.random.default_rng(seed)
    runs, eps = s.shape
    stats = np.empty(samples)
    for b in range(samples):
        r = rng.integers(0, runs, size=runs)
        e = rng.integers(0, eps, size=(runs, eps))
        stats[b] = iqm(s[r[:, None], e].mean(axis=1))
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(stats, [alpha, 1.0 - alpha])
    return iqm(s.mean(axis=1)), float(lo), float(hi)


def summarise(results: Sequence[EpisodeResult], samples: int = 2000, seed: int = 0) -> dict[str, dict[str, float]]:
    """Mean and 95 % bootstrap CI of every metric in :data:`METRICS` over the episodes."""
    out = {}
    for m in METRICS:
        mean, lo, hi = bootstrap_ci([r.metric(m) for r in results], samples=samples, seed=seed)
        out[m] = {"mean": mean, "ci_low": lo, "ci_high": hi}
    out["episodes"] = {"mean": float(len(results)), "ci_low": math.nan, "ci_high": math.nan}
    return out


def paired_successes(a: Sequence[bool], b: Sequence[bool]) -> dict[str, int]:
    """Episodes that policies ``a`` and ``b`` (per-episode successes on the same seeds, in one order)
    both succeed in, only ``a``, only ``b``, and neither: the discordant pairs a paired (McNemar) reading
    of two success rates rests on."""
    x, y = np.asarray(a, bool), np.asarray(b, bool)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"paired successes need two equally long episode lists, got {x.shape} and {y.shape}")
    return {
        "both": int((x & y).sum()),
        "only_a": int((x & ~y).sum()),
        "only_b": int((~x & y).sum()),
        "neither": int((~x & ~y).sum()),
    }


def json_safe(x: Any) -> Any:
    """NaN and infinities become null (strict JSON)."""
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, np.generic):
        return json_safe(x.item())
    return x
