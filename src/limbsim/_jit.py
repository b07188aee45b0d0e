"""The compile options of the hot kernels, in one place.

``kernel`` compiles without numba's reference counting (``_nrt=False``): the kernels allocate
nothing, and skipping the atomic increments on every array argument halves the cost of a
right-hand side. They are cached on disk (``cache=True``), so only a machine's first run compiles.
"""

from __future__ import annotations

from typing import Any

from numba import njit

_njit: Any = njit  # numba's stubs do not list the private _nrt option


def kernel(**options: Any) -> Any:
    """Decorator: ``njit(cache=True, _nrt=False, **options)``."""
    return _njit(cache=True, _nrt=False, **options)
