"""``falter figures``: regenerate the thesis's figures (registered by :func:`add_parser` in falter_gym.cli)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

DEFAULT_OUT = Path("docs/figures")
"""Where ``falter figures`` writes by default (the PNGs docs/thesis.md shows)."""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``figures`` subcommand to the ``falter`` command line."""
    p = subparsers.add_parser("figures", help="regenerate the thesis's figures (PNGs) from the simulator")
    p.add_argument("--out", default=str(DEFAULT_OUT), help=f"output folder (default {DEFAULT_OUT})")
    p.add_argument(
        "--only", nargs="+", default=None, metavar="NAME", help="figures to make: names or prefixes (e.g. fig6)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the randomised figures (fig. 8.4's noise)")
    p.add_argument("--list", action="store_true", help="list the figure names and exit")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Make the figures, print one line (or more) of numbers per figure; 2 on an unknown name."""
    from falter_gym.figures.registry import FIGURES, generate_figures, select

    if args.list:
        for name, fn in FIGURES.items():
            print(f"{name}: {(fn.__doc__ or '').strip().splitlines()[0]}")
        return 0
    try:
        names = select(args.only)
    except ValueError as err:
        print(f"falter figures: {err}")
        return 2
    total = time.perf_counter()
    for name in names:
        t0 = time.perf_counter()
        (result,) = generate_figures(args.out, [name], args.seed)
        print(f"{result.path} ({time.perf_counter() - t0:.1f} s): {result.summary}")
    print(f"{len(names)} figures in {time.perf_counter() - total:.1f} s")
    return 0
