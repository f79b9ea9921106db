"""`njit_cached`: numba.njit with the on-disk cache wherever numba can write one.

The project's compiled kernels (the controller's actor, the actuator net's tanh, the update's
GRU loop) cache their machine code next to the source, so a node starts without recompiling.
Where neither that directory nor a user cache directory is writable (a read-only install run by
another user, a container without $HOME), `numba.njit(cache=True)` raises "no locator
available" when the module is imported, and the node would not start at all. Then the kernel
is compiled without a cache instead, at every start (about 1-2 s), and a warning says how to
give numba a cache (NUMBA_CACHE_DIR).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numba


def njit_cached(**options: Any) -> Callable[[Callable], Callable]:
    """`numba.njit(cache=True, **options)`, or without the cache if numba has nowhere to put it."""

    def decorate(fn: Callable) -> Callable:
        try:
            return numba.njit(cache=True, **options)(fn)
        except RuntimeError as exc:  # numba: "cannot cache function ...: no locator available"
            warnings.warn(
                f"{fn.__module__}.{fn.__name__} is compiled at every start, without a cache: "
                f"{exc} (set NUMBA_CACHE_DIR to a writable directory)",
                RuntimeWarning,
                stacklevel=2,
            )
            return numba.njit(cache=False, **options)(fn)

    return decorate
