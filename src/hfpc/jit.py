"""The compiler of the per-step path: numba, its functions cached on disk.

numba compiles a function on its first call and, with ``cache=True``, keeps the machine
code beside the source (``__pycache__``) or, where that is not writable (a wheel in a
read-only site-packages), in the user's cache folder (``NUMBA_CACHE_DIR`` overrides both):
numba's own rules. :mod:`hfpc.sim.compiled` says on stderr when a run compiles, and when
nothing could be cached.

numba invalidates a cached function when its own file changes, not when a function or a
constant it uses from another file does (the law in ``kernel.py`` is compiled into
``stepper.py``'s entry points, the record's columns into both). So every hfpc function's
cache is stamped with one digest of all the files the compiled step is made of
(:data:`SOURCES`): a change to any of them recompiles all of it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any, Final, TypeVar, cast

from numba import njit
from numba.core import caching

F = TypeVar("F", bound=Callable[..., Any])

PACKAGE: Final = Path(__file__).resolve().parent
SOURCES: Final = (
    "jit.py", "control/kernel.py", "control/redundancy.py", "control/gains.py", "control/table.py",
    "model/arm_kernel.py", "sim/blob.py", "sim/record.py", "sim/stepper.py", "sim/mujoco_plant.py",
)
"""The files of the compiled step, relative to the package."""
DIGEST: Final = hashlib.sha256(b"".join((PACKAGE / f).read_bytes() for f in SOURCES)).hexdigest()


def _stamped(base: type) -> type:
    """A subclass of numba's cache locator ``base`` that claims hfpc's files only and stamps
    their caches with :data:`DIGEST` instead of the one file's own stamp."""

    class Locator(base):
        def get_source_stamp(self) -> tuple[str, str]:
            return ("hfpc", DIGEST)

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            if not Path(py_file).resolve().is_relative_to(PACKAGE):
                return None
            return super().from_function(py_func, py_file)

    Locator.__name__ = Locator.__qualname__ = f"Hfpc{base.__name__}"
    return Locator


if not any(c.__name__.startswith("Hfpc") for c in caching.CacheImpl._locator_classes):
    _OURS: list[Any] = [_stamped(b) for b in (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                                              caching.UserWideCacheLocator)]
    caching.CacheImpl._locator_classes[:0] = _OURS


def jit(fn: F) -> F:
    """Compile ``fn`` (nopython, no GIL held, cached on disk)."""
    return cast(F, njit(cache=True, nogil=True)(fn))


def jit_inline(fn: F) -> F:
    """:func:`jit`, inlined into its callers (a small accessor)."""
    return cast(F, njit(cache=True, nogil=True, inline="always")(fn))
