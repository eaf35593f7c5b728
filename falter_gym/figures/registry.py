"""The registry of the thesis's figures: :data:`FIGURES` and :func:`generate_figures` (``falter figures``)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from falter_gym.figures.cli import DEFAULT_OUT
from falter_gym.figures.longterm import fig8_2_8_3_floor_map, fig8_4_dead_reckoning
from falter_gym.figures.output import FigureResult
from falter_gym.figures.sensing import fig4_3_4_4_depth_binary, fig4_6_pixel_geometry, fig7_5_7_6_sensor_clamping
from falter_gym.figures.situational import (
    fig6_2_spiral,
    fig6_3_targets,
    fig6_4_kalman,
    fig6_8_6_9_astar,
    fig6_10_6_11_cubic,
    fig6_12_6_13_planner,
)

FigureFn = Callable[[Path, int], FigureResult]

#: Every figure, in thesis order: registry name -> function ``(out_dir, seed) -> FigureResult``.
FIGURES: dict[str, FigureFn] = {
    "fig4_3_4_4_depth_binary": fig4_3_4_4_depth_binary,
    "fig4_6_pixel_geometry": fig4_6_pixel_geometry,
    "fig6_2_spiral": fig6_2_spiral,
    "fig6_3_targets": fig6_3_targets,
    "fig6_4_kalman": fig6_4_kalman,
    "fig6_8_6_9_astar": fig6_8_6_9_astar,
    "fig6_10_6_11_cubic": fig6_10_6_11_cubic,
    "fig6_12_6_13_planner": fig6_12_6_13_planner,
    "fig7_5_7_6_sensor_clamping": fig7_5_7_6_sensor_clamping,
    "fig8_2_8_3_floor_map": fig8_2_8_3_floor_map,
    "fig8_4_dead_reckoning": fig8_4_dead_reckoning,
}


def select(only: Sequence[str] | None = None) -> list[str]:
    """Registry names to run: all, or those in ``only`` (a name, or a prefix such as ``fig6``), thesis order.

    Raises:
        ValueError: a name that matches no figure, listing the known names.
    """
    if not only:
        return list(FIGURES)
    chosen: set[str] = set()
    for key in only:
        hits = [name for name in FIGURES if name == key or name.startswith(key)]
        if not hits:
            raise ValueError(f"unknown figure {key!r}; known: {', '.join(FIGURES)}")
        chosen.update(hits)
    return [name for name in FIGURES if name in chosen]


def generate_figures(
    out_dir: str | Path = DEFAULT_OUT, only: Sequence[str] | None = None, seed: int = 0
) -> list[FigureResult]:
    """Run the selected figures (see :func:`select`) into ``out_dir``; returns their results in order."""
    names = select(only)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [FIGURES[name](out, seed) for name in names]


__all__ = ["DEFAULT_OUT", "FIGURES", "FigureResult", "generate_figures", "select"]
