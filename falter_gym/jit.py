"""numba's ``njit(cache=True, nogil=True)`` where numba is installed, else the function as it is.

Compiled loops in falter_gym keep a numpy or pure-Python reference beside them (tested to give the same
results), so a missing numba only costs speed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    from numba import njit as _njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    HAVE_NUMBA = False


def jit(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` compiled (cached on disk, releasing the GIL), or ``fn`` itself without numba."""
    return _njit(cache=True, nogil=True)(fn) if HAVE_NUMBA else fn
