"""Live outputs of one episode: Foxglove WebSocket server, real-time pacing, viewer, video.

``hfpc run paper --live [--port P] [--rate R]`` streams the episode's channels
(/hfpc/state, /tf, /scene, /events, and /camera/side with --video) to the
foxglove-sdk WebSocket server on 127.0.0.1, while the MCAP file is written as
usual: the episode's one foxglove Context has two sinks, the MCAP writer and
the server. The server advertises the Time capability and the simulation time
is broadcast every BROADCAST_PERIOD_S of simulation time. The simulation is
paced so that simulation time runs at R times the wall clock (monotonic
clock, sleeping in the on_batch hook; default R = 1 with --live or --viewer,
no pacing otherwise). Everything that can be refused (port in use, no
display for --viewer, no GL for --video, an existing --mp4) is refused by
:meth:`EpisodeOutputs.open`, before the episode runs; :meth:`EpisodeOutputs.close`
stops the server, the viewer and the video whatever happened.

Connect the Foxglove app with "Open connection" -> Foxglove WebSocket ->
``ws://127.0.0.1:8765``. foxglove-sdk 0.30 speaks the subprotocol
``foxglove.sdk.v1`` (it refuses a client that offers only ``foxglove.websocket.v1``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from hfpc.errors import ConfigError, check_positive

HOST: Final = "127.0.0.1"
"""The server listens on loopback only."""
DEFAULT_PORT: Final = 8765
"""The Foxglove app's default WebSocket port."""
BROADCAST_PERIOD_S: Final = 0.01
"""Simulation time is broadcast to clients every this much simulation time [s]."""
MIN_SLEEP_S: Final = 0.002
"""The pacer sleeps only when the simulation is this far ahead of the wall clock [s]."""

Hook = Callable[[np.ndarray], None]
"""Called with each batch of step rows (:data:`hfpc.sim.record.ROW`)."""


class Pacer:
    """An on_batch hook that holds simulation time to ``rate`` x wall-clock time.

    rate: simulation seconds per wall second (1 = real time). The first batch's first
    time and ``time.monotonic()`` are the origin; a batch ending at simulation time t waits
    until ``origin + (t - t0) / rate``. It only sleeps when at least MIN_SLEEP_S ahead,
    so it never slows a simulation that is already slower than the target.
    """

    def __init__(self, rate: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.rate = check_positive("--rate", rate)
        self._clock = clock
        self._origin: tuple[float, float] | None = None
        self.slept_s = 0.0
        """Total time slept so far [s]."""

    def __call__(self, rows: np.ndarray) -> None:
        now = self._clock()
        if self._origin is None:
            self._origin = (now, float(rows["t"][0]))
        wall0, t0 = self._origin
        ahead = wall0 + (float(rows["t"][-1]) - t0) / self.rate - now
        if ahead >= MIN_SLEEP_S:
            time.sleep(ahead)
            self.slept_s += ahead


class TimeBroadcaster:
    """An on_batch hook: ``server.broadcast_time(t_ns)`` on a grid of ``period_s`` of simulation
    time [s]: a batch that reaches the next grid point broadcasts the last one it reached."""

    def __init__(self, server: Any, period_s: float = BROADCAST_PERIOD_S) -> None:
        self._server = server
        self._period_ns = max(1, round(check_positive("period_s", period_s, "s") * 1e9))
        self._next_ns = 0
        self.count = 0

    def __call__(self, rows: np.ndarray) -> None:
        t_ns = round(float(rows["t"][-1]) * 1e9)
        if t_ns >= self._next_ns:
            grid = t_ns // self._period_ns * self._period_ns
            self._next_ns = grid + self._period_ns
            self._server.broadcast_time(grid)
            self.count += 1


def start_live_server(context: Any, port: int = DEFAULT_PORT, name: str = "hfpc") -> Any:
    """The foxglove WebSocket server on HOST:port, fed by ``context``, with the Time capability.

    port 0 picks a free port (read it back from ``server.port``). A port in use is a
    one-line ConfigError.
    """
    import foxglove
    from foxglove.websocket import Capability

    try:
        return foxglove.start_server(
            name=name, host=HOST, port=port, capabilities=[Capability.Time], context=context
        )
    except RuntimeError as exc:
        text = str(exc).strip().splitlines()
        why = text[0].removeprefix("FoxgloveError: ") if text else type(exc).__name__
        raise ConfigError(
            f"--port {port} cannot be used on {HOST} ({why}); pass another --port or stop the other server"
        ) from None


def check_port(port: object) -> int:
    """``port`` as an int in 0..65535 (0 = any free port), else ConfigError."""
    try:
        p = int(str(port), 10)
    except ValueError:
        raise ConfigError(f"--port must be an integer in 0..65535, got {port!r}") from None
    if not 0 <= p <= 65535:
        raise ConfigError(f"--port must be an integer in 0..65535, got {port!r}")
    return p


@dataclass(frozen=True)
class OutputOptions:
    """What ``hfpc run`` adds to an episode beyond its MCAP log.

    rate: simulation seconds per wall second, None = as fast as possible
    (with live or viewer, None means 1). video_fps [frames per second of simulation time].
    """

    live: bool = False
    port: int = DEFAULT_PORT
    rate: float | None = None
    viewer: bool = False
    video: bool = False
    video_fps: float = 30.0
    mp4: Path | None = None

    @property
    def pace(self) -> float | None:
        """The pacing rate in force: ``rate``, or 1 with live / viewer, or None (unpaced)."""
        if self.rate is not None:
            return self.rate
        return 1.0 if (self.live or self.viewer) else None

    @property
    def any(self) -> bool:
        return self.live or self.viewer or self.video or self.rate is not None


class EpisodeOutputs:
    """The live server, pacer, viewer and video of one episode, and the Context they share.

    Use :meth:`open` (everything refused there, before the episode), pass
    :meth:`episode_kwargs` to ``run_episode``, and :meth:`close` at the end.
    """

    def __init__(self) -> None:
        self.context: Any = None
        self.server: Any = None
        self.video: Any = None
        self.hooks: list[Hook] = []
        self._stack = ExitStack()

    @classmethod
    def open(cls, options: OutputOptions, scenario: Any, *, overwrite: bool = False) -> EpisodeOutputs:
        """Check and start what ``options`` asks for; ConfigError / RenderError if it cannot be.

        Order: the display for --viewer, the --mp4 path, the GL context for --video, the
        viewer window, the server last; anything started is stopped if a later part fails.
        """
        out = cls()
        if not options.any:
            return out
        if options.viewer:
            from hfpc.view.viewer import check_display

            check_display()
        if options.mp4 is not None:
            from hfpc.view.video import check_mp4_path

            check_mp4_path(options.mp4, overwrite)
        try:
            if options.live or options.video:
                import foxglove

                out.context = foxglove.Context()
            if options.video:
                from hfpc.view.video import open_video

                out.video = open_video(out.context, scenario, fps=options.video_fps, mp4=options.mp4)
                out._stack.callback(out.video.close)
                out.hooks.append(out.video)
            if options.viewer:
                from hfpc.view.viewer import open_viewer

                viewer = open_viewer(scenario)
                out._stack.callback(viewer.close)
                out.hooks.append(viewer)
            if options.live:
                out.server = start_live_server(out.context, options.port)
                out._stack.callback(out.server.stop)
                out.hooks.append(TimeBroadcaster(out.server))
            pace = options.pace
            if pace is not None:
                out.hooks.append(Pacer(pace))
        except BaseException:
            out.close()
            raise
        return out

    @property
    def port(self) -> int | None:
        """The live server's port, or None without --live."""
        return int(self.server.port) if self.server is not None else None

    def on_batch(self, rows: np.ndarray) -> None:
        """Every hook, in order: video, viewer, time broadcast, pacing."""
        for hook in self.hooks:
            hook(rows)

    def episode_kwargs(self) -> dict[str, Any]:
        """``context`` and ``on_batch`` for ``run_episode`` (empty when nothing was asked for)."""
        kw: dict[str, Any] = {}
        if self.context is not None:
            kw["context"] = self.context
        if self.hooks:
            kw["on_batch"] = self.on_batch
        return kw

    def close(self) -> None:
        """Stop the server, close the viewer, finish the video (idempotent, in reverse order)."""
        self._stack.close()

    def __enter__(self) -> EpisodeOutputs:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
