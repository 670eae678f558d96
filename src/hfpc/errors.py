"""The exceptions hfpc raises: one root class, so callers can catch ours only."""

from __future__ import annotations

import signal


class HfpcError(Exception):
    """Root of every error hfpc raises on purpose."""


class ConfigError(HfpcError, ValueError):
    """A parameter is outside its allowed values.

    The message names the parameter, the allowed values and the value given,
    on one line, e.g. ``wall_stiffness must be a finite number > 0 [N/m], got -5.0``.
    """


class ModelError(HfpcError):
    """A model file is missing, malformed or lacks an element hfpc needs."""


class EpisodeError(HfpcError):
    """An episode could not run to its end (the status says why)."""


class DivergedError(EpisodeError):
    """A plant's state became non-finite: the episode ends with status "diverged"."""


def check_positive(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as float if it is finite and > 0, else raise ConfigError."""
    v = _as_float(name, value, unit)
    if not v > 0.0:
        raise ConfigError(f"{name} must be a finite number > 0{_u(unit)}, got {value!r}")
    return v


def check_nonnegative(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as float if it is finite and >= 0, else raise ConfigError."""
    v = _as_float(name, value, unit)
    if not v >= 0.0:
        raise ConfigError(f"{name} must be a finite number >= 0{_u(unit)}, got {value!r}")
    return v


def check_finite(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as float if it is a finite number, else raise ConfigError."""
    return _as_float(name, value, unit)


def _u(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def _as_float(name: str, value: object, unit: str = "") -> float:
    import math

    if isinstance(value, bool):
        raise ConfigError(f"{name} must be a finite number{_u(unit)}, got {value!r}")
    if not isinstance(value, (int, float)):
        try:
            v = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ConfigError(f"{name} must be a finite number{_u(unit)}, got {value!r}") from None
    else:
        v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{name} must be a finite number{_u(unit)}, got {value!r}")
    return v


class StorageError(HfpcError):
    """Writing an output failed (a full disk, an I/O error): exit code 1, not bad input."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C's KeyboardInterrupt (hfpc.cli installs the handler)."""

    signum = signal.SIGTERM


def raise_terminated(signum: int, frame: object) -> None:
    """A SIGTERM handler that raises :class:`Terminated` (as SIGINT raises KeyboardInterrupt)."""
    raise Terminated()
