"""hfpc run --live / --viewer / --video: WebSocket streaming, pacing, refusals, camera frames.

The live test runs the CLI in a subprocess and talks to it with a plain
`websockets` client on loopback (Foxglove WebSocket protocol: serverInfo,
advertise, subscribe, binary opcode 1 = message data, opcode 2 = time).
The server is started on ``--port 0`` and the test reads the port from the
``live: ws://127.0.0.1:PORT`` line the CLI prints once the server listens. Every
wait is bounded and waits on what the process prints or sends, not on a clock.
The video tests skip, with the reason, where no headless GL backend (EGL /
OSMesa) loads.
"""

from __future__ import annotations

import asyncio
import io
import json
import os
import queue
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

import hfpc.view.live
from helpers import make_rows, require, require_module
from hfpc.cli import main
from hfpc.log.channels import TOPICS
from hfpc.log.reader import read_metadata, read_states
from hfpc.view.live import MIN_SLEEP_S, Pacer, TimeBroadcaster

SRC = str(Path(__file__).resolve().parents[1] / "src")
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
"""foxglove-sdk 0.30 accepts foxglove.sdk.v1 only; offer both, as the Foxglove app does."""
LIVE_LINE = re.compile(r"^live: ws://127\.0\.0\.1:(\d+) ")


def _run_args(tmp_path: Path, *extra: str, duration: str = "0.4") -> list[str]:
    out = str(tmp_path / "out")
    return ["run", "paper", "--duration", duration, "--no-plot", "--out", out, "--name", "e", *extra]


# --- refusals: one line, exit 2, nothing written ------------------------------------------


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--mp4", "x.mp4"], "--mp4 needs --video"),
        (["--port", "9000"], "--port needs --live"),
        (["--video-fps", "10"], "--video-fps needs --video"),
        (["--live", "--port", "70000"], "--port must be an integer in 0..65535"),
        (["--live", "--port", "abc"], "--port must be an integer in 0..65535"),
        (["--rate", "0"], "--rate must be a finite number > 0"),
        (["--rate", "nan"], "--rate must be a finite number"),
        (["--video", "--video-fps", "-1"], "--video-fps must be a finite number > 0"),
        (["--video", "--mp4", "x.avi"], "--mp4 must be a path ending in .mp4"),
    ],
)
def test_output_flag_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], needle: str
) -> None:
    assert main(_run_args(tmp_path, *extra)) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_viewer_without_display_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert main(_run_args(tmp_path, "--viewer")) == 2
    err = capsys.readouterr().err
    assert "--viewer needs a display" in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_port_in_use_is_refused_before_anything_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        assert main(_run_args(tmp_path, "--live", "--port", str(port))) == 2
    err = capsys.readouterr().err
    assert f"--port {port} cannot be used on 127.0.0.1" in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


# --- pacing and time broadcast --------------------------------------------------------------


def _rec(t: float) -> Any:
    """A batch of one step row at t [s]."""
    return make_rows(1, t=t)


class _Clock:
    """A wall clock that moves only when slept on (or when told to), for the Pacer."""

    def __init__(self) -> None:
        self.now = 0.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        assert seconds >= 0.0
        self.sleeps.append(seconds)
        self.now += seconds


def test_pacer_holds_simulation_time_to_rate(monkeypatch: pytest.MonkeyPatch) -> None:
    """On a clock that only sleeps move: 0.4 s of simulation at rate 4 takes 0.1 s of wall
    time, in sleeps of at least MIN_SLEEP_S."""
    clock = _Clock()
    monkeypatch.setattr(hfpc.view.live.time, "sleep", clock.sleep)
    pacer = Pacer(4.0, clock=clock)
    for k in range(401):  # 0.4 s of simulation at 1 ms
        pacer(_rec(k * 1e-3))
    elapsed = clock.now
    assert 0.095 <= elapsed < 0.5, elapsed  # 0.4 s / 4 = 0.1 s of wall time
    assert 0.1 - MIN_SLEEP_S <= elapsed <= 0.1 + 1e-12
    assert all(s >= MIN_SLEEP_S for s in clock.sleeps) and pacer.slept_s == pytest.approx(elapsed)


def test_pacer_never_slows_a_slow_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A simulation already slower than the rate (here 2 ms of wall time per 1 ms step at
    rate 1) is never put to sleep."""
    clock = _Clock()
    monkeypatch.setattr(hfpc.view.live.time, "sleep", clock.sleep)
    pacer = Pacer(1.0, clock=clock)
    for k in range(100):
        pacer(_rec(k * 1e-3))
        clock.now += 2e-3
    assert clock.sleeps == [] and pacer.slept_s == 0.0


def test_time_broadcaster_every_10_ms_of_simulation_time() -> None:
    """Step by step, every 10 ms; in batches of 20 ms, the last 10 ms grid point each batch
    reached (never a time past the batch's last state)."""
    sent: list[int] = []
    b = TimeBroadcaster(SimpleNamespace(broadcast_time=sent.append))
    for k in range(100):
        b(_rec(k * 1e-3))
    assert sent == [k * 10_000_000 for k in range(10)]
    sent.clear()
    b = TimeBroadcaster(SimpleNamespace(broadcast_time=sent.append))
    for k in range(5):
        b(make_rows(20, t=np.arange(20 * k, 20 * k + 20) * 1e-3))
    assert sent == [10_000_000, 30_000_000, 50_000_000, 70_000_000, 90_000_000]


# --- live: a WebSocket client on loopback ---------------------------------------------------


async def _subscribe(ws: Any, sub_id: int, channel_id: int, retry: int = 0) -> None:
    """Subscribe to a channel. foxglove-sdk 0.30.3 answers a subscribe sent within ~1 ms of
    the advertise with status "Unknown channel ID" (a race in the server; the Foxglove app
    subscribes later): the client retries on that status, backing off 10 ms more each time."""
    if retry:
        await asyncio.sleep(0.01 * retry)
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": channel_id}]}))


async def _client(port: int, deadline: float) -> dict[str, Any]:
    import websockets

    seen: dict[str, Any] = {"topics": {}, "states": [], "times": [], "info": None, "closed": False}
    # the CLI printed the port once the server listened: one connect, no polling
    ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=10)
    sub_id, retries = 7, 0
    try:
        while time.monotonic() < deadline and len(seen["states"]) < 200:
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - time.monotonic()))
            except (TimeoutError, websockets.ConnectionClosed):
                seen["closed"] = True
                break
            if isinstance(msg, str):
                op = json.loads(msg)
                if op["op"] == "serverInfo":
                    seen["info"] = op
                elif op["op"] == "advertise":
                    for ch in op["channels"]:
                        seen["topics"][ch["topic"]] = ch
                        if ch["topic"] == "/hfpc/state":
                            await _subscribe(ws, sub_id, ch["id"])
                elif op["op"] == "status" and "Unknown channel" in op.get("message", "") and retries < 10:
                    retries += 1  # see _subscribe
                    await _subscribe(ws, sub_id, seen["topics"]["/hfpc/state"]["id"], retries)
            elif msg[0] == 1:  # message data: u32 subscription id, u64 log time [ns], payload
                sid, log_time = struct.unpack_from("<IQ", msg, 1)
                assert sid == sub_id
                seen["states"].append((log_time, len(msg) - 13))
            elif msg[0] == 2:  # time: u64 [ns]
                seen["times"].append(struct.unpack_from("<Q", msg, 1)[0])
    finally:
        await ws.close()
    return seen


def _read_lines(stream: Any, lines: queue.Queue[str | None]) -> None:
    for line in stream:
        lines.put(line)
    lines.put(None)  # end of output


def _wait_for_port(lines: queue.Queue[str | None], printed: list[str], deadline: float) -> int:
    """The port of the ``live: ws://127.0.0.1:PORT`` line, read as the CLI prints it."""
    while True:
        line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        assert line is not None, f"hfpc run ended without a live line: {printed}"
        printed.append(line)
        m = LIVE_LINE.match(line)
        if m:
            return int(m.group(1))


def test_live_streams_the_episode_channels(tmp_path: Path) -> None:
    from hfpc.log.schema import STATE_MESSAGE_SIZE

    # an episode that outlasts the client on any machine (the test stops it with SIGTERM)
    args = _run_args(tmp_path, "--live", "--port", "0", "--rate", "2", duration="3600")
    cmd = [sys.executable, "-u", "-m", "hfpc", *args]  # -u: each line arrives as it is printed
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue[str | None] = queue.Queue()
    printed: list[str] = []
    reader = threading.Thread(target=_read_lines, args=(proc.stdout, lines), daemon=True)
    reader.start()
    try:
        port = _wait_for_port(lines, printed, time.monotonic() + 60.0)
        assert port > 0
        seen = asyncio.run(_client(port, time.monotonic() + 60.0))
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
        reader.join(timeout=10)
        err = proc.stderr.read() if proc.stderr is not None else ""
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
    while (line := lines.get(timeout=10)) is not None:  # the rest, up to the reader's end mark
        printed.append(line)
    out = "".join(printed)
    assert proc.returncode == 143, err
    assert f"live: ws://127.0.0.1:{port}" in out
    assert seen["info"] is not None and "time" in seen["info"]["capabilities"]
    assert set(TOPICS) <= set(seen["topics"]), seen["topics"].keys()
    assert seen["topics"]["/hfpc/state"]["encoding"] == "protobuf"
    states = seen["states"]
    assert len(states) == 200, f"{len(states)} state messages received"
    times = [t for t, _ in states]
    assert times == sorted(times) and all(t >= 0 for t in times)
    assert {n for _, n in states} == {STATE_MESSAGE_SIZE}
    assert seen["times"] and all(t % 10_000_000 == 0 for t in seen["times"])
    # the MCAP sink got everything the episode ran, whatever the client saw
    log = tmp_path / "out" / "e.mcap"
    steps = int(read_metadata(log)["result"]["steps"])
    assert len(read_states(log)["t"]) == steps and steps * 1_000_000 > times[-1]


# --- video ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def gl() -> str:
    from hfpc.view.video import CameraRenderer, RenderError, video_model

    try:
        with CameraRenderer(video_model()) as r:
            return r.backend
    except RenderError as exc:
        require(f"no headless OpenGL here (needs EGL or OSMesa): {exc}")
        raise


def _images(path: Path) -> list[tuple[int, Any]]:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(m.log_time, msg) for _, _, m, msg in reader.iter_decoded_messages(topics=["/camera/side"])]


def test_video_frames_in_the_log(tmp_path: Path, gl: str) -> None:
    from PIL import Image

    assert main(_run_args(tmp_path, "--video")) == 0
    images = _images(tmp_path / "out" / "e.mcap")
    t_last = 0.399  # 400 steps of 1 ms
    assert len(images) == int(t_last * 30) + 1 == 12
    period = round(1e9 / 30)
    for k, (log_time, msg) in enumerate(images):
        assert k * period <= log_time < k * period + 1_000_000  # the first 1 ms step on or after k / 30 s
        assert msg.timestamp.seconds * 1_000_000_000 + msg.timestamp.nanos == log_time
        assert msg.frame_id == "camera_side" and msg.format == "jpeg"
        img = np.asarray(Image.open(io.BytesIO(msg.data)).convert("RGB"))
        assert img.shape == (480, 640, 3)
        assert img.std() > 10.0 and len(np.unique(img.reshape(-1, 3), axis=0)) > 100  # not one flat colour


def test_video_shows_the_contact_force_arrow(gl: str) -> None:
    from hfpc.view.video import CameraRenderer, video_model

    model = video_model()
    with CameraRenderer(model) as r:
        q = np.array(model.key_qpos[0])
        without = r.render(q, 0.0).astype(int)
        with_force = r.render(q, 20.0).astype(int)
    changed = np.abs(with_force - without).sum(axis=2) > 60
    red = (with_force[..., 0] > 150) & (with_force[..., 1] < 80)
    assert (changed & red).sum() > 50  # a red arrow appears near the tip


def test_video_mp4(tmp_path: Path, gl: str) -> None:
    require_module("imageio_ffmpeg", "--mp4 needs the extra 'video'")
    import imageio_ffmpeg as ffmpeg
    mp4 = tmp_path / "side.mp4"
    assert main(_run_args(tmp_path, "--video", "--mp4", str(mp4), duration="0.3")) == 0
    frames, secs = ffmpeg.count_frames_and_secs(str(mp4))
    assert frames == 9 and abs(secs - 0.3) < 0.05


def test_video_without_gl_is_refused_before_anything_runs(tmp_path: Path) -> None:
    """For real, not through a mock: MUJOCO_GL=osmesa where libOSMesa is not installed (it is
    not on this machine, and CI does not install it): exit 2 with the one line, nothing
    written, and none of the "Exception ignored in GLContext.__del__" traceback that the
    half-built OSMesa context printed at exit."""
    import ctypes.util

    from rel_helpers import Ran, cmd, env

    require(None if ctypes.util.find_library("OSMesa") is None
            else "libOSMesa is installed here: this test needs a GL backend that is absent")
    no_gl = {**env(), "MUJOCO_GL": "osmesa"}
    p = subprocess.run(cmd(*_run_args(tmp_path, "--video")), cwd=tmp_path, env=no_gl, capture_output=True,
                       text=True, timeout=120)
    r = Ran(p.returncode, p.stdout, p.stderr)
    assert r.code == 2, r.err
    assert r.err_lines == [r.err_lines[0]] and "offscreen rendering unavailable" in r.err_lines[0], r.err
    assert "osmesa" in r.err and "Traceback" not in r.err and "Exception ignored" not in r.err
    assert r.out == "" and not (tmp_path / "out").exists()


def test_mp4_replaces_a_planted_link_without_writing_through_it(tmp_path: Path, gl: str) -> None:
    """ffmpeg opens its output by name (and -y overwrites): it writes in a private folder and
    the finished video is renamed over the link; the link's target is untouched."""
    require_module("imageio_ffmpeg", "--mp4 needs the extra 'video'")
    target = tmp_path / "precious.txt"
    target.write_text("kept")
    (tmp_path / "side.mp4").symlink_to(target)
    args = _run_args(tmp_path, "--video", "--mp4", str(tmp_path / "side.mp4"), "--force", duration="0.1")
    assert main(args) == 0
    assert target.read_text() == "kept"
    assert not (tmp_path / "side.mp4").is_symlink() and (tmp_path / "side.mp4").stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "precious.txt", "side.mp4"]
