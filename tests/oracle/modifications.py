"""The learning law's robust-adaptive modifications, in their readable form.

Each is the oracle of the same modification in :mod:`hfpc.control.law`, written from its
definition rather than as the product's recursion where the two can differ:

- :class:`StiffnessEstimate`: kappa^ = sum_k w_k F_k p_k / sum_k w_k p_k^2 over every
  sample so far with F_k > 1 N and p_k > 0, with the exponential weights
  w_k = a (1 - a)^(n - k) of forgetting a per sample (a batch sum, not the product's
  running one);
- :class:`ForceObserver`: the force the law uses, last step's value moved by the wall
  model kappa max(0, p) along the tip's motion since, then a share a of the way to the
  reading.
"""

from __future__ import annotations

from dataclasses import dataclass, field

MIN_FORCE = 1.0
"""Readings at or below this [N] are not samples of the wall."""


@dataclass
class StiffnessEstimate:
    """Forgetting share ``a`` per sample; ``nominal`` [N/m] until the first sample."""

    a: float
    nominal: float
    samples: list[tuple[float, float]] = field(default_factory=list)
    """(F [N], p [m]) of every step, in order; those that are not samples too (weight 0)."""

    def value(self) -> float:
        weights = [self.a * (1.0 - self.a) ** (len(self.samples) - 1 - k) for k in range(len(self.samples))]
        num = sum(w * F * p for w, (F, p) in zip(weights, self.samples, strict=True) if _counts(F, p))
        den = sum(w * p * p for w, (F, p) in zip(weights, self.samples, strict=True) if _counts(F, p))
        return num / den if den > 0.0 else self.nominal

    def add(self, F: float, p: float) -> None:
        """A step's reading F [N] at penetration p [m]; only a sample forgets the older ones."""
        if _counts(F, p):
            self.samples.append((F, p))


def _counts(F: float, p: float) -> bool:
    return F > MIN_FORCE and p > 0.0


@dataclass
class ForceObserver:
    """Correction share ``a`` per step; no estimate before the first step."""

    a: float
    estimate: float | None = None
    penetration: float = 0.0

    def force(self, reading: float, penetration: float, kappa: float) -> float:
        """The force [N] the law uses at this step's reading [N] and penetration [m]."""
        if self.estimate is None:
            return reading
        moved = self.estimate + kappa * (max(0.0, penetration) - max(0.0, self.penetration))
        return (1.0 - self.a) * moved + self.a * reading

    def advance(self, used: float, penetration: float) -> None:
        self.estimate, self.penetration = used, penetration
