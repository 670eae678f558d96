"""How long a run or a sweep will take, from a quick measurement on this machine.

Work of at least PROBE_ABOVE_STEPS physics steps is measured before it starts: the longest
of its episodes is run for PROBE_STEPS and for 5 x PROBE_STEPS steps (logged to a
temporary folder when the real work logs), and the difference of the two wall times per
step is the cost of a step, without the fixed cost of building the simulation and opening
the log (well under a second in all). Work estimated to take more than LONG_S is announced
on stderr before it starts, with its size; shorter work starts without a word. The
measurement decides only whether and what is printed, never what runs.
"""

from __future__ import annotations

import signal
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Final

from hfpc.scenario import Scenario

PROBE_STEPS: Final = 500
"""Steps of the shorter measuring episode (the longer one has five times as many): the
2,000 steps between them take 0.05 to 0.2 s here, a few times the spread of building the
simulation (the estimate is good to a few tens of percent)."""
PROBE_ABOVE_STEPS: Final = 1_000_000
"""Work of fewer physics steps is not measured: about 30 s at the ~30 us a step of the
paper episode here, so under LONG_S unless a step costs over 60 us."""
LONG_S: Final = 60.0
"""Work estimated to take longer than this [s of wall time] is announced before it starts."""


def step_cost(scenario: Scenario, log: bool) -> float:
    """Wall time of one physics step of ``scenario`` on this machine [s], logged to MCAP as
    the real episode is when ``log``. A signal during the measurement stops it and is raised
    (KeyboardInterrupt, or Terminated for SIGTERM), so the work it measures never starts."""
    from hfpc.errors import Terminated
    from hfpc.sim.episode import run_episode

    wall = []
    with tempfile.TemporaryDirectory(prefix="hfpc-estimate-") as tmp:
        for k in (1, 5):
            probe = scenario.with_overrides({"duration": k * PROBE_STEPS * scenario.dt})
            start = time.perf_counter()
            r = run_episode(probe, log_path=Path(tmp) / f"probe{k}.mcap" if log else None, record=False)
            wall.append(time.perf_counter() - start)
            if r.stop_signal is not None:
                raise Terminated() if r.stop_signal == signal.SIGTERM else KeyboardInterrupt()
    per_step = (wall[1] - wall[0]) / (4 * PROBE_STEPS)
    return per_step if per_step > 0.0 else wall[1] / (5 * PROBE_STEPS)  # noise beat the difference


def estimate_text(what: str, steps: int, cost_s: float, processes: int, paced_s: float = 0.0) -> str | None:
    """The note for work of ``steps`` physics steps at ``cost_s`` a step [s] on ``processes``
    processes, at least ``paced_s`` long [s] when paced to the wall clock; None when the
    estimate is LONG_S or less."""
    seconds = max(steps * cost_s / max(processes, 1), paced_s)
    if not seconds > LONG_S:
        return None
    on = f" on {processes} processes" if processes > 1 else ""
    paced = " (paced to the wall clock)" if paced_s >= steps * cost_s / max(processes, 1) else ""
    about = "at least" if paced and not cost_s else "about"
    measured = f", from {1e6 * cost_s:.3g} us a step measured here on {6 * PROBE_STEPS} steps" \
        if cost_s else ""
    return (f"hfpc: {what}: {about} {duration_text(seconds)}{on}{paced}{measured}; Ctrl-C or SIGTERM stops "
            "it with its logs closed")


def long_work_note(what: str, scenarios: Sequence[Scenario], processes: int, pace: float | None = None,
                   log: bool = True) -> str | None:
    """The stderr note before running ``scenarios`` on ``processes`` processes (``pace``:
    simulated seconds per wall second, None unpaced), or None for work that is not long.
    Measures (:func:`step_cost`) only unpaced work of PROBE_ABOVE_STEPS steps or more; paced
    work longer than LONG_S is announced at its paced length, a lower bound."""
    steps = sum(s.n_steps for s in scenarios)
    paced_s = max(s.duration for s in scenarios) / pace if pace else 0.0
    if paced_s > LONG_S:  # long whatever a step costs: the pace is a lower bound, nothing to measure
        return estimate_text(what, steps, 0.0, processes, paced_s)
    if steps < PROBE_ABOVE_STEPS:
        return None
    return estimate_text(what, steps, step_cost(max(scenarios, key=lambda s: s.n_steps), log), processes)


def duration_text(seconds: float) -> str:
    """``75 s``, ``14 min``, ``2.3 h`` or ``3.1 days``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 172800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"
