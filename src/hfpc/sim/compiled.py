"""The compiled step's first use in an environment: said on stderr, done once.

The first run after an install (or after a change of hfpc's source) compiles the per-step
path, which takes tens of seconds; :func:`ensure` says so on stderr before it starts
("compiling the controller, once"), compiles every entry point with a two-step episode on
each plant, and says where the result is cached, or that it could not be cached (then
every process compiles again). Later processes load the machine code from the cache.
A sweep calls it before it starts its workers, so they load rather than each compile.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Any

_CHECKED: list[bool] = []


def _entry_points() -> list[Any]:
    """The caches of what an episode runs: the ideal plant's step, MuJoCo's callback (the
    cached C function and the functions Python calls around it), the arm's terms (the
    two-link closed form the setup evaluates, and the dispatch of every arm)."""
    from numba.core.caching import FunctionCache

    from hfpc.model.arm_kernel import arm_terms, two_link_terms
    from hfpc.sim import mujoco_plant, stepper

    dispatchers: list[Any] = [stepper.ideal_steps, mujoco_plant.finish, mujoco_plant.wall_now, two_link_terms,
                              arm_terms]
    return [d._cache for d in dispatchers] + [FunctionCache(mujoco_plant._control_c)]


def cached(cache: Any) -> bool:
    """Whether numba's on-disk ``cache`` holds machine code for this source."""
    try:
        return bool(cache._cache_file._load_index())
    except Exception:  # a cache numba cannot read is a cache that is not there
        return False


def cache_folder() -> Path:
    """Where numba caches the compiled step."""
    from hfpc.sim import stepper

    dispatcher: Any = stepper.ideal_steps
    return Path(dispatcher._cache._cache_path)


def ensure(*, quiet: bool = False) -> None:
    """Compile the per-step path now if this environment has no cached copy (once per
    process): a line on stderr before and after, unless ``quiet``."""
    if _CHECKED:
        return
    entries = _entry_points()
    if all(cached(d) for d in entries):
        _CHECKED.append(True)
        return
    if not quiet:
        print("hfpc: compiling the controller and the plants' step, once (about a minute); later runs "
              f"load it from {cache_folder()}", file=sys.stderr, flush=True)
    start = time.monotonic()
    _warm()
    _CHECKED.append(True)
    if quiet:
        return
    took = time.monotonic() - start
    folder = cache_folder()
    if all(cached(d) for d in entries) or os.access(folder, os.W_OK):
        print(f"hfpc: compiled in {took:.0f} s", file=sys.stderr, flush=True)
    else:
        print(f"hfpc: compiled in {took:.0f} s, but {folder} is not writable: every process compiles "
              "again; set NUMBA_CACHE_DIR to a writable folder", file=sys.stderr, flush=True)


def _warm() -> None:
    """Two steps of the paper episode on each plant: every entry point compiled (and cached)."""
    import numpy as np

    from hfpc.scenario import Scenario
    from hfpc.sim import record
    from hfpc.sim.build import make_sim

    for plant in ("ideal", "mujoco"):
        s = Scenario(plant=plant, duration=0.002)
        sim = make_sim(s)
        buf, flags = record.empty(2), np.zeros(2)
        with sim.running():
            sim.steps(buf, flags, 2)
