"""Offscreen camera frames of an episode: ``/camera/side`` in the log, optionally an MP4.

Every 1/fps s of *simulation* time (default 30 fps) the model's camera "side" is
rendered offscreen at 640x480, JPEG-encoded and logged as a foxglove
``CompressedImage`` (frame_id ``camera_side``, timestamp and log_time = the
step's simulation time) on the episode's foxglove Context, so it lands in the
MCAP file and on a live WebSocket server alike. With ``mp4`` the same frames
are piped to the ffmpeg binary shipped inside the ``imageio-ffmpeg`` wheel
(optional extra ``video``; no system ffmpeg needed), at fps frames per second
of video, i.e. the video plays in simulation time.

The frame is drawn from the step's joint angles on a private copy of the
plant's model (kinematics and collision only: ``mj_fwdPosition`` never runs the
process-global control callback), so it works for the ideal plant too and
never touches the simulation's own ``MjData``. The wall's force on the arm is
drawn as a red arrow at the tip, FORCE_ARROW_SCALE long per newton (as in
/scene), and t and F are printed in the top-left corner.

GL backend: MuJoCo picks its OpenGL platform once, when ``mujoco`` is first
imported, from ``MUJOCO_GL``; hfpc imports mujoco long before a renderer is
made. So this module makes its GL context itself: the backend named by
``MUJOCO_GL`` if that is egl or osmesa, else EGL, then OSMesa. On this
machine EGL works on the CPU (Mesa llvmpipe, no GPU); OSMesa is not
installed (``libOSMesa`` missing). Where neither loads, :class:`RenderError`
says so on one line (the CLI exits 2 before the episode runs).

Shadows, reflections and multisampling are off: on a CPU renderer (Mesa
llvmpipe) each of them multiplies the cost of a frame, which
:func:`video_frame_cost` measures.
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
import time
from collections.abc import Generator, Sequence
from pathlib import Path
from typing import Any, Final

import mujoco
import numpy as np

from hfpc.errors import ConfigError, HfpcError, StorageError, check_positive
from hfpc.log.scene import FORCE_ARROW_SCALE  # [m/N], as /scene: 20 N draws 0.2 m
from hfpc.log.writer import one_line

VIDEO_TOPIC: Final = "/camera/side"
CAMERA: Final = "side"
FRAME_ID: Final = "camera_side"
WIDTH: Final = 640
"""Frame width [px]; the model's offscreen buffer (``<visual><global offwidth>``) must hold it."""
HEIGHT: Final = 480
"""Frame height [px]."""
DEFAULT_FPS: Final = 30.0
"""Frames per second of simulation time."""
JPEG_QUALITY: Final = 85
_ARROW_RGBA: Final = np.array([0.9, 0.1, 0.1, 1.0], dtype=np.float32)
GL_BACKENDS: Final = ("egl", "osmesa")
"""Headless GL backends tried in this order when MUJOCO_GL does not name one."""


class RenderError(HfpcError):
    """Offscreen rendering is not available here (no EGL / OSMesa) or the camera is unusable."""


def gl_backends() -> tuple[str, ...]:
    """Backends to try: MUJOCO_GL if it is egl or osmesa, else GL_BACKENDS in order."""
    env = os.environ.get("MUJOCO_GL", "").strip().lower()
    return (env,) if env in GL_BACKENDS else GL_BACKENDS


def make_gl_context(width: int, height: int) -> tuple[Any, str]:
    """A current headless GL context and its backend name; RenderError if none loads."""
    failures = []
    for name in gl_backends():
        try:
            if name == "egl":
                from mujoco.egl import GLContext
            else:
                from mujoco.osmesa import GLContext
            ctx = _freed_if_made(GLContext)(width, height)
            ctx.make_current()
            return ctx, name
        except Exception as exc:  # ImportError, OSError, GL errors: try the next one
            text = str(exc).strip().splitlines()
            failures.append(f"{name}: {type(exc).__name__}{': ' + text[0] if text else ''}")
    raise RenderError("offscreen rendering unavailable (MUJOCO_GL egl / osmesa): " + "; ".join(failures))


def _freed_if_made(backend: type) -> type:
    """The backend's GLContext class, whose ``__del__`` frees only a context its
    ``__init__`` finished making: OSMesa's, when the library is missing, fails in
    ``__init__`` before it sets its attributes, and its ``__del__`` would then print
    "Exception ignored in: GLContext.__del__" with a traceback at exit."""

    class Made(backend):
        _made = False

        def __init__(self, width: int, height: int) -> None:
            super().__init__(width, height)
            self._made = True

        def __del__(self) -> None:
            if self._made:
                super().__del__()

    return Made


class CameraRenderer:
    """Offscreen RGB frames of one camera of ``model``, drawn from joint angles.

    ``model`` is modified (visual settings only): pass a model of its own.
    width, height [px]; the frame is (height, width, 3) uint8, top row first.
    """

    def __init__(
        self, model: mujoco.MjModel, camera: str = CAMERA, width: int = WIDTH, height: int = HEIGHT
    ) -> None:
        cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cam_id < 0:
            raise RenderError(f"camera must name a camera of the model, got {camera!r}")
        off_w, off_h = model.vis.global_.offwidth, model.vis.global_.offheight
        if width > off_w or height > off_h:
            raise ConfigError(
                f"frame size must fit the model's offscreen buffer {off_w}x{off_h} px, got {width}x{height}"
            )
        vis = model.vis
        vis.quality.offsamples = 0  # 4x MSAA triples the cost on llvmpipe
        vis.scale.contactwidth = 0.05
        vis.scale.contactheight = 0.02
        self.model = model
        self.data = mujoco.MjData(model)
        self.width, self.height = width, height
        self._tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
        self._gl, self.backend = make_gl_context(width, height)
        try:
            self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        except Exception as exc:
            self._gl.free()
            raise RenderError(f"offscreen rendering unavailable ({self.backend}): {exc}") from None
        self._scene = mujoco.MjvScene(model, maxgeom=1000)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = cam_id
        self._opt = mujoco.MjvOption()
        self._opt.geomgroup[:] = 1  # the wall and the tip are in group 3 (collision)
        self._opt.flags[mujoco.mjtVisFlag.mjVIS_CONTACTPOINT] = 1
        self._pert = mujoco.MjvPerturb()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._closed = False

    def render(
        self, q: Sequence[float] | np.ndarray, force: float = 0.0, overlay: tuple[str, str] | None = None
    ) -> np.ndarray:
        """The frame at the model's n joint angles q [rad] with the wall's force [N] as an arrow at the tip.

        overlay: (labels, values), newline-separated rows, printed in the top-left corner.
        The returned array is reused by the next call: copy it to keep it.
        """
        if self._closed:
            raise RenderError("render called after close()")
        d = self.data
        d.qpos[:] = q
        mujoco.mj_fwdPosition(self.model, d)
        self._gl.make_current()
        scn = self._scene
        mujoco.mjv_updateScene(
            self.model, d, self._opt, self._pert, self._cam, mujoco.mjtCatBit.mjCAT_ALL, scn
        )
        if force > 0.0 and scn.ngeom < scn.maxgeom:
            tip = d.site_xpos[self._tip]
            tail = np.array(tip, dtype=np.float64)
            head = tail - np.array([FORCE_ARROW_SCALE * force, 0.0, 0.0])
            g = scn.geoms[scn.ngeom]
            arrow = mujoco.mjtGeom.mjGEOM_ARROW
            mujoco.mjv_initGeom(g, arrow, np.zeros(3), np.zeros(3), np.zeros(9), _ARROW_RGBA)
            mujoco.mjv_connector(g, arrow, 0.008, tail, head)
            scn.ngeom += 1
        mujoco.mjr_render(self._rect, scn, self._con)
        if overlay is not None:
            font, corner = mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT
            mujoco.mjr_overlay(font, corner, self._rect, overlay[0], overlay[1], self._con)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._con)
        return self._rgb[::-1]

    def close(self) -> None:
        """Free the GL resources (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._con.free()
        self._gl.free()

    def __enter__(self) -> CameraRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def overlay_text(t: float, force: float) -> tuple[str, str]:
    """The corner text of a frame: simulation time t [s] and contact force [N]."""
    return "t\nF", f"{t:.3f} s\n{force:.2f} N"


def encode_jpeg(frame: np.ndarray, quality: int = JPEG_QUALITY) -> bytes:
    """JPEG bytes of an (H, W, 3) uint8 RGB frame (PIL)."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(frame).save(buf, format="JPEG", quality=quality)
    return buf.getvalue()


def mp4_available() -> bool:
    """Whether an MP4 writer is installed: the ``imageio-ffmpeg`` wheel (extra ``video``)."""
    try:
        import imageio_ffmpeg

        return bool(imageio_ffmpeg.get_ffmpeg_exe())
    except Exception:
        return False


def check_mp4_path(path: Path, overwrite: bool = False) -> Path:
    """``path`` if an MP4 can be written there, else ConfigError (one line)."""
    from hfpc.safe_files import check_replaceable

    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise ConfigError(f"--mp4 must be a path ending in .mp4, got {str(path)!r}")
    check_replaceable("--mp4", path)
    if os.path.lexists(path) and not overwrite:
        raise ConfigError(f"--mp4 {path} already exists; pass --force to overwrite it")
    if not mp4_available():
        raise ConfigError("--mp4 needs imageio-ffmpeg (pip install 'hfpc[video]'); it is not installed")
    return path


class Mp4Writer:
    """Frames piped to the ffmpeg binary of imageio-ffmpeg (H.264, yuv420p) at ``fps`` [1/s].

    ffmpeg opens its output by name and would follow a link planted there, so it writes
    into a private folder made beside ``path`` (``mkdtemp``: mode 0700, a new name), and
    :meth:`close` renames the finished file over ``path`` (a link there is replaced, never
    written through); a video that cannot be finished is removed with its folder.
    """

    def __init__(self, path: Path, width: int, height: int, fps: float) -> None:
        import imageio_ffmpeg

        self.path = Path(path)
        self.frames = 0
        size = (width, height)
        self._gen: Generator[None, bytes, None] | None = None
        self._private: Path | None = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._private = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.", dir=self.path.parent))
            gen = imageio_ffmpeg.write_frames(
                str(self._private / "video.mp4"), size, fps=fps, quality=7, macro_block_size=16,
                ffmpeg_log_level="error",
            )
            gen.send(None)  # starts ffmpeg
            self._gen = gen
        except Exception as exc:
            self._discard()
            text = str(exc).strip().splitlines()
            why = text[0] if text else type(exc).__name__
            raise ConfigError(f"--mp4 {self.path} cannot be written ({why})") from None

    def _discard(self) -> None:
        """Remove the private folder and what is in it."""
        if self._private is not None:
            shutil.rmtree(self._private, ignore_errors=True)
            self._private = None

    def write(self, frame: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 RGB frame."""
        if self._gen is None:
            raise HfpcError(f"Mp4Writer.write after close() of '{self.path}'")
        self._gen.send(np.ascontiguousarray(frame).tobytes())
        self.frames += 1

    def close(self) -> None:
        """Finish the file and rename it to ``path`` (idempotent); StorageError (and no file)
        if ffmpeg cannot finish it."""
        if self._gen is None or self._private is None:
            return
        gen, self._gen = self._gen, None
        try:
            gen.close()
            os.replace(self._private / "video.mp4", self.path)
        except Exception as exc:
            raise StorageError(f"--mp4 {self.path} cannot be finished: {one_line(exc)}") from None
        finally:
            self._discard()


class VideoRecorder:
    """An ``on_batch`` hook: the camera frame every 1/fps s of simulation time.

    context: the episode's foxglove Context (the channel is created on it at once,
    so the MCAP writer and a WebSocket server added to it both carry it).
    model: a model of its own (see :class:`CameraRenderer`). fps [1/s of simulation time].
    mp4: also write the frames there (see :class:`Mp4Writer`).
    Frames fall on the grid k / fps: a step at time t renders when t has reached the next
    grid point, so an episode whose last step is at t_last has floor(t_last fps) + 1 frames.
    """

    def __init__(
        self, context: Any, model: mujoco.MjModel, *, fps: float = DEFAULT_FPS, mp4: Path | None = None
    ) -> None:
        from foxglove.channels import CompressedImageChannel

        fps = check_positive("--video-fps", fps, "1/s")
        self.fps = fps
        self.renderer = CameraRenderer(model)
        self.n = int(model.nq)
        """The arm's joints: the values of a row's q the frames are drawn from."""
        self._period_ns = max(1, round(1e9 / fps))
        self._next_ns = 0
        self.frames = 0
        self.render_s = 0.0
        """Wall time spent rendering and encoding so far [s]."""
        self._mp4: Mp4Writer | None = None
        try:
            self._channel = CompressedImageChannel(VIDEO_TOPIC, context=context)
            if mp4 is not None:
                self._mp4 = Mp4Writer(mp4, self.renderer.width, self.renderer.height, fps)
        except BaseException:
            self.renderer.close()
            raise

    def __call__(self, rows: np.ndarray) -> None:
        t_ns = np.rint(rows["t"] * 1e9).astype(np.int64)
        k = int(np.searchsorted(t_ns, self._next_ns))
        while k < len(rows):
            at = int(t_ns[k])
            self._next_ns = (at // self._period_ns + 1) * self._period_ns
            self.log_frame(at, rows["q"][k, : self.n].tolist(), float(rows["force"][k]))
            k = int(np.searchsorted(t_ns, self._next_ns))

    def log_frame(self, t_ns: int, q: Sequence[float], force: float) -> None:
        """Render, encode and log one frame at simulation time t_ns [ns] of the n joint angles q
        [rad] (and append it to the MP4)."""
        from foxglove.messages import CompressedImage, Timestamp

        start = time.perf_counter()
        frame = self.renderer.render(q, force, overlay_text(t_ns / 1e9, force))
        data = encode_jpeg(frame)
        sec, nsec = divmod(t_ns, 1_000_000_000)
        stamp = Timestamp(sec=sec, nsec=nsec)
        msg = CompressedImage(timestamp=stamp, frame_id=FRAME_ID, data=data, format="jpeg")
        self._channel.log(msg, log_time=t_ns)
        if self._mp4 is not None:
            self._mp4.write(frame)
        self.frames += 1
        self.render_s += time.perf_counter() - start

    def close(self) -> None:
        """Finish the MP4 and free the renderer (idempotent)."""
        try:
            if self._mp4 is not None:
                self._mp4.close()
        finally:
            self.renderer.close()


def video_model(scenario: Any = None) -> mujoco.MjModel:
    """A fresh compiled plant model for rendering (the scenario's, default the paper's)."""
    from hfpc.model.plant import build_plant
    from hfpc.presets import preset

    return build_plant(scenario if scenario is not None else preset("paper")).model


def video_frame_cost(n_frames: int = 60) -> dict[str, float | int | str]:
    """Cost of one /camera/side frame: render (GL + read-back) and JPEG encode, on this machine.

    Renders ``n_frames`` frames of the paper's arm sweeping through contact (after 3
    warm-up frames) and returns means in milliseconds of wall time: ``render_ms``,
    ``encode_ms``, ``total_ms``, ``cpu_ms`` (process CPU time per frame, render + encode:
    llvmpipe runs on the CPU), ``jpeg_kb`` (mean size [KiB]), and ``backend``,
    ``width``, ``height``, ``n_frames``, ``setup_ms`` (GL context + model, once).
    Raises RenderError where no headless GL backend loads.
    """
    if n_frames < 1:
        raise ConfigError(f"n_frames must be an integer >= 1, got {n_frames!r}")
    t0 = time.perf_counter()
    model = video_model()
    with CameraRenderer(model) as r:
        setup = time.perf_counter() - t0
        q_home = np.array(model.key_qpos[0]) if model.nkey else np.zeros(model.nq)
        qs = [q_home + np.array([0.3, -0.2]) * np.sin(k / 10.0) for k in range(n_frames + 3)]
        for q in qs[:3]:
            encode_jpeg(r.render(q, 20.0, overlay_text(0.0, 20.0)))
        render = encode = 0.0
        size = 0
        c0 = time.process_time()
        for k, q in enumerate(qs[3:]):
            a = time.perf_counter()
            frame = r.render(q, 20.0 + k % 5, overlay_text(k / 30.0, 20.0 + k % 5))
            b = time.perf_counter()
            size += len(encode_jpeg(frame))
            render += b - a
            encode += time.perf_counter() - b
        cpu = time.process_time() - c0
        backend = r.backend
    n = n_frames
    return {
        "backend": backend,
        "width": WIDTH,
        "height": HEIGHT,
        "n_frames": n,
        "setup_ms": 1e3 * setup,
        "render_ms": 1e3 * render / n,
        "encode_ms": 1e3 * encode / n,
        "total_ms": 1e3 * (render + encode) / n,
        "cpu_ms": 1e3 * cpu / n,
        "jpeg_kb": size / n / 1024,
    }


def open_video(
    context: Any, scenario: Any, *, fps: float = DEFAULT_FPS, mp4: Path | None = None
) -> VideoRecorder:
    """The VideoRecorder of ``scenario`` on ``context`` (its own compiled model)."""
    return VideoRecorder(context, video_model(scenario), fps=fps, mp4=mp4)
