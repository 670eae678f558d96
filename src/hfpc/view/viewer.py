"""MuJoCo's passive viewer, synced from the episode's step hook (``hfpc run --viewer``).

The viewer shows a private copy of the plant's model whose joint angles are set
from each batch's last step (kinematics and collision only: ``mj_fwdPosition`` never
runs the process-global control callback), so it works for the ideal plant
too and never touches the simulation's own ``MjData``. Closing the window
stops the syncing; the episode runs on. It needs a display: where neither
DISPLAY nor WAYLAND_DISPLAY is set (headless machines, CI) :func:`check_display`
refuses ``--viewer`` on one line before anything runs. On macOS the passive
viewer needs the ``mjpython`` launcher (MuJoCo's rule).
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, Final

import mujoco
import numpy as np

from hfpc.errors import ConfigError

SYNC_PERIOD_S: Final = 1.0 / 60.0
"""The viewer is synced at a step only when this much wall time [s] has passed since the
last sync: a display shows about 60 frames/s, and syncing at every physics step would
make the episode slower than real time on a CPU renderer."""


def has_display() -> bool:
    """Whether a window can open: DISPLAY or WAYLAND_DISPLAY set (Linux); always on macOS / Windows."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def check_display() -> None:
    """ConfigError (one line) if there is no display for ``--viewer``."""
    if not has_display():
        raise ConfigError(
            "--viewer needs a display, but neither DISPLAY nor WAYLAND_DISPLAY is set "
            "(headless: use --live for Foxglove or --video for camera frames)"
        )


class PassiveViewer:
    """An ``on_batch`` hook that shows the episode in ``mujoco.viewer.launch_passive``.

    Called with every batch; syncs the window to its last step at most every SYNC_PERIOD_S
    of wall time.

    model: a model of its own (the viewer's copy of the plant).
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        check_display()
        import mujoco.viewer

        self.model = model
        self.data = mujoco.MjData(model)
        if model.nkey:
            self.data.qpos[:] = model.key_qpos[0]
        mujoco.mj_fwdPosition(model, self.data)
        self._handle: Any = mujoco.viewer.launch_passive(model, self.data)
        self._last = -float("inf")
        self.syncs = 0

    def __call__(self, rows: np.ndarray) -> None:
        h = self._handle
        now = time.monotonic()
        if h is None or now - self._last < SYNC_PERIOD_S or not h.is_running():
            return
        self._last = now
        self.syncs += 1
        with h.lock():
            n = self.model.nq  # the row's joint fields hold the record's width, the arm's first
            self.data.qpos[:] = rows["q"][-1, :n]
            self.data.qvel[:] = rows["qd"][-1, :n]
            self.data.time = float(rows["t"][-1])
            mujoco.mj_fwdPosition(self.model, self.data)
        h.sync()

    def close(self) -> None:
        """Close the window (idempotent)."""
        if self._handle is not None:
            h, self._handle = self._handle, None
            h.close()


def open_viewer(scenario: Any) -> PassiveViewer:
    """The PassiveViewer of ``scenario`` (its own compiled model)."""
    check_display()
    from hfpc.view.video import video_model

    return PassiveViewer(video_model(scenario))
