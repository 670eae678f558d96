"""How well an episode tracked: ``ok``, ``degraded`` or ``failed``, with the reasons in words.

An episode that completes can still have tracked badly (a force error the size of the
force, a tip that keeps leaving the wall, a network that adds error, a torque that
chatters); its status says only that it ran. The verdict judges the tracking from the
episode's :class:`~hfpc.sim.metrics.Metrics`, against the scenario's ``verdict_*``
thresholds (each a field with its unit and bounds, ``hfpc params``). Every check looks at
the late window, t >= 2 s, after the approach:

- the late force error RMS against the reference's scale (the mean |F_s|);
- the times the tip left the wall;
- the share of the unknown torque u the network cancels (controllers with a network,
  where RMS |u| >= SHARE_MIN_U): below 0 the network adds error;
- torque chatter: the RMS of tau's step-to-step change against the RMS of tau;
- the growth of |W^| over the late window;
- on an arm with more joints than task coordinates, the RMS of the redundant velocity error
  |H- (dq - dq_s)| (the theorem's third claim; 0 on a square arm, never judged there).

The worst level of any check is the verdict; an episode that diverged or failed is
``failed``; one with no late window (shorter than 2 s) is ``unjudged``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from hfpc.control.table import NETWORK_CONTROLLERS
from hfpc.scenario import Scenario
from hfpc.sim.metrics import LATE_START, Metrics

LEVELS: Final = ("ok", "degraded", "failed", "unjudged")
FIELDS: Final = ("tracking", "tracking_reason")
"""The verdict's columns in a sweep's table and fields in a log's result record."""

SHARE_MIN_U: Final = 1.0
"""RMS |u| [N m] below which the network's share is not judged: with almost nothing unknown
(an exact model, no T_d) the share of a tiny u is noise."""


@dataclass(frozen=True)
class Verdict:
    """level: one of LEVELS; reasons: one sentence per check that is not ok (for an ok
    episode, the force error against the reference's scale)."""

    level: str
    reasons: tuple[str, ...]

    @property
    def reason(self) -> str:
        return "; ".join(self.reasons)

    @property
    def poor(self) -> bool:
        """Degraded or failed."""
        return self.level in ("degraded", "failed")

    def to_dict(self) -> dict[str, str]:
        return {"tracking": self.level, "tracking_reason": self.reason}

    def line(self) -> str:
        """``tracking failed: <reasons>``, the one line a warning prints."""
        return f"tracking {self.level}: {self.reason}"


def judge(m: Metrics, s: Scenario) -> Verdict:
    """The verdict of metrics ``m`` of an episode of scenario ``s``."""
    if m.status in ("diverged", "error"):
        return Verdict("failed", (f"the episode {m.status}: {m.reason}",))
    if math.isnan(m.force_rms_late):
        return Verdict("unjudged", (f"the episode ended at t = {m.t_end:.3g} s, before the late window "
                                    f"(t >= {LATE_START:g} s)",))
    checks: list[tuple[str, str]] = []  # (level, reason)

    def grade(value: float, degraded: float, failed: float) -> str:
        return "failed" if value > failed else "degraded" if value > degraded else "ok"

    scale = max(m.force_ref_late, 1.0)
    share = m.force_rms_late / scale
    force_text = (f"late force RMS {m.force_rms_late:.3g} N is {100 * share:.3g} % of the mean force "
                  f"{scale:.3g} N")
    checks.append((grade(share, s.verdict_force_degraded, s.verdict_force_failed), force_text))
    losses = m.contact_losses_late
    if losses >= s.verdict_losses_degraded:
        level = "failed" if losses >= s.verdict_losses_failed else "degraded"
        checks.append((level, f"tip left the wall {losses} time{'s' if losses != 1 else ''} after "
                              f"t = {LATE_START:g} s"))
    if s.controller in NETWORK_CONTROLLERS and m.u_rms >= SHARE_MIN_U and not math.isnan(m.nn_share):
        if m.nn_share < 0.0:
            checks.append(("failed", f"the network adds error: {100 * m.nn_share:.3g} % of u"))
        elif m.nn_share < s.verdict_share_degraded:
            checks.append(("degraded", f"the network cancels only {100 * m.nn_share:.3g} % of u"))
    if not math.isnan(m.chatter_late):
        level = grade(m.chatter_late, s.verdict_chatter_degraded, s.verdict_chatter_failed)
        if level != "ok":
            checks.append((level, f"torque chatters: its step-to-step change is {100 * m.chatter_late:.3g} "
                                  f"% of its RMS after t = {LATE_START:g} s (peak {m.tau_peak:.4g} N m)"))
    if m.null_rms_late > 0.0:
        level = grade(m.null_rms_late, s.verdict_null_degraded, s.verdict_null_failed)
        if level != "ok":
            checks.append((level, f"the self-motion does not follow dq_s: RMS |H- (dq - dq_s)| "
                                  f"{m.null_rms_late:.3g} rad/s after t = {LATE_START:g} s"))
    w0 = m.w_norm_late_start
    if s.controller in NETWORK_CONTROLLERS and w0 > 0.0 and m.w_norm > s.verdict_w_growth * w0:
        checks.append(("degraded", f"|W^| grew from {w0:.3g} to {m.w_norm:.3g} after t = {LATE_START:g} s"))
    worst = max((lvl for lvl, _ in checks), key=LEVELS.index)
    reasons = tuple(text for lvl, text in checks if lvl != "ok") or (force_text,)
    return Verdict(worst, reasons)
