"""The thesis's figures regenerated from the simulator and the planning code (issue 7, docs/thesis.md).

``falter figures [--out docs/figures] [--only NAME ...]`` runs
:func:`falter_gym.figures.registry.generate_figures`; every function in its ``FIGURES`` writes one PNG and
returns the plotted numbers (:class:`falter_gym.figures.output.FigureResult`). This package init imports
nothing, so that registering the subcommand (:mod:`falter_gym.figures.cli`) stays cheap.
"""
