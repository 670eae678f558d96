"""The compiler of the per-step path: numba, its functions cached on disk.

numba compiles a function on its first call and, with ``cache=True``, keeps the machine
code beside the source (``__pycache__``) or, where that is not writable (a wheel in a
read-only site-packages), in the user's cache folder (``NUMBA_CACHE_DIR`` overrides both):
numba's own rules. :mod:`hfpc.sim.compiled` says on stderr when a run compiles, and when
nothing could be cached.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

from numba import njit

F = TypeVar("F", bound=Callable[..., Any])


def jit(fn: F) -> F:
    """Compile ``fn`` (nopython, no GIL held, cached on disk)."""
    return cast(F, njit(cache=True, nogil=True)(fn))


def jit_inline(fn: F) -> F:
    """:func:`jit`, inlined into its callers (a small accessor)."""
    return cast(F, njit(cache=True, nogil=True, inline="always")(fn))
