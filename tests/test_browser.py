"""The log and the shipped layout in a real Foxglove-compatible app (Lichtblick), in headless Chromium.

File: a 6 s episode with --video is served (Range + CORS) with the app and
opened through the app's remote-file data source with the episode's layout,
seeked to t = 5 s (in contact): the two-link ``paper`` episode with
layouts/hfpc.json and the three-link ``redundant`` one with layouts/hfpc3.json
(the file tests are parametrized over the two). Each page is loaded once; each
test reads it: every panel and its title, the plot legends against the log's
values at the seek time and inside their panels, the 3D panel's pixels (each
link where /tf puts it), the Image panel's pixels, no page errors. Live:
``hfpc run learning --live --port 0 --rate 1`` with the app on its WebSocket:
the legends change and the 3D panel moves while the episode runs.

Every wait polls a condition until a deadline and then asserts the last
reading; nothing sleeps and then expects. Screenshots go to
tests/screenshots/ (git-ignored). Select these tests with ``-m browser``;
where the app, Chromium or playwright is missing they skip (with CI=true
they fail), see tests/browser.py.
"""

from __future__ import annotations

import base64
import io
import json
import math
import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pytest

from browser import (
    CHROMIUM_ARGS,
    SCREENSHOTS,
    VIEWPORT,
    app_dir,
    chromium_path,
    file_url,
    live_url,
    require_browser,
    static_server,
)
from helpers import require
from hfpc.log.reader import read_states
from hfpc.log.scene import ARROW_SHAFT_DIAMETER, FORCE_ARROW_SCALE, LINK_DIAMETER, ArmGeometry
from hfpc.model.plant import build_plant
from hfpc.presets import preset
from hfpc.view.layout import layout_path

LAYOUT = layout_path(2)

pytestmark = pytest.mark.browser

SRC = str(Path(__file__).resolve().parents[1] / "src")
SEEK_S = 5.0
"""Where the file test seeks [s]: in contact, force and tip moving."""
DURATION_S = "6"
"""The file tests' episodes [s]: 6 s with 30 fps video is 2-6 s to run and 3-5 MB."""
ARM_PANEL = "3D!hfpcarm"
"""The layouts' 3D panel."""
LOAD_TIMEOUT_S = 90.0
"""Deadline for the app to show the data (5-15 s here on 2 cores)."""

ALLOWED_CONSOLE_ERRORS = (
    # The 3D panel reports its follow frame and the grid layer's frame as missing until the
    # first /tf message has arrived (and in live mode until the first is received): normal.
    re.compile(r"missing transform|frame not found|frame \S+ not found|no coordinate frames found", re.I),
)
"""Console errors that are not failures (the page logs these at load before /tf; they are
warnings in this build, allowed at error level too in case a build promotes them)."""

T = TypeVar("T")


def wait_for(read: Callable[[], T], ok: Callable[[T], bool], timeout: float, poll: float = 0.25) -> T:
    """Call ``read`` until ``ok`` holds of its result or ``timeout`` [s] passes; the last result."""
    deadline = time.monotonic() + timeout
    while True:
        value = read()
        if ok(value) or time.monotonic() >= deadline:
            return value
        time.sleep(poll)


# --- reading the page --------------------------------------------------------------------

_PANEL_JS = """(ids) => {
  const out = {};
  for (const id of ids) {
    const root = document.querySelector(`[data-testid="panel-mouseenter-container ${id}"]`);
    if (!root) continue;
    const header = root.querySelector('header[data-testid="mosaic-drag-handle"]');
    const legend = [], rows = [];
    for (const el of root.querySelectorAll('[data-testid="plot-legend-row-path-label"]')) {
      const value = el.parentElement && el.parentElement.nextElementSibling;
      legend.push([el.textContent, value ? value.textContent : null]);
      const q = el.getBoundingClientRect();
      rows.push([el.textContent, q.top, q.bottom]);
    }
    const r = root.getBoundingClientRect();
    const h = header ? header.getBoundingClientRect().height : 0;
    out[id] = {
      title: header && header.firstElementChild ? header.firstElementChild.textContent : null,
      legend: legend,
      rows: rows,
      body: [r.x, r.y + h, r.width, r.height - h],
    };
  }
  return out;
}"""


def layout_panels(layout: dict[str, Any]) -> list[str]:
    def ids(node: object) -> list[str]:
        if isinstance(node, str):
            return [node]
        assert isinstance(node, dict)
        return ids(node["first"]) + ids(node["second"])

    return ids(layout["layout"])


def expected_title(cfg: dict[str, Any]) -> str:
    title = cfg["lichtblickPanelTitle"]
    assert cfg["foxglovePanelTitle"] == title
    return str(title)


_PATH = re.compile(r"^/hfpc/state\.(\w+)(?:\[(\d+)\])?$")


def plot_paths(layout: dict[str, Any]) -> dict[str, dict[str, tuple[str, int | None]]]:
    """Plot panel id -> {legend label: (read_states key, index or None)} from the layout."""
    out = {}
    for pid, cfg in layout["configById"].items():
        if pid.startswith("Plot!"):
            rows = {}
            for p in cfg["paths"]:
                m = _PATH.match(p["value"])
                assert m, p
                rows[p["label"]] = (m[1], None if m[2] is None else int(m[2]))
            out[pid] = rows
    return out


def display_tolerance(text: str, value: float) -> float:
    """What a legend value printed as ``text`` may differ from the log's ``value`` by.

    The legend prints the float64 with JavaScript's shortest round-trip formatting
    (12.137221401592486), so it is the log's value to float64 precision: half a unit
    of the last printed digit (a rounding display would be held to its digits too),
    at least 4 ulp for the formatting. The neighbouring samples, 1 ms away, differ by
    more than 1e-9 relative in every plotted field that changes, so this also tells
    which sample is shown."""
    mantissa = text.strip().lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exp = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    return max(0.5 * 10.0 ** (exp - decimals), 4 * np.spacing(abs(value)))


def png_array(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int16)


def link_pixels(img: np.ndarray) -> np.ndarray:
    """Where an RGB screenshot has the links' colour (see :func:`colour_counts`)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (b > 110) & (r < 90) & (b - g > 50)


def colour_counts(img: np.ndarray) -> dict[str, int]:
    """Pixels of the scene's colours (src/hfpc/log/scene.py), shaded, in an RGB screenshot.

    link: LINK_RGBA (0.2, 0.45, 0.85), blue; tip: TIP_RGBA (0.95, 0.6, 0.1), orange;
    ref: REF_RGBA (0.1, 0.8, 0.2), green; force: FORCE_RGBA (0.9, 0.1, 0.1), red.
    Thresholds leave room for lighting; the grid (#9bbcde) and the background (light
    grey) fall in none of them."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return {
        "link": int(np.count_nonzero(link_pixels(img))),
        "tip": int(np.count_nonzero((r > 170) & (g > 90) & (g < 200) & (b < 90) & (r - g > 40))),
        "ref": int(np.count_nonzero((g > 120) & (g - r > 50) & (g - b > 50))),
        "force": int(np.count_nonzero((r > 130) & (g < 70) & (b < 70))),
    }


@dataclass
class Page:
    """An app page and what it reported."""

    page: Any
    layout: dict[str, Any]
    errors: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    _cdp: Any = None

    def panels(self) -> dict[str, dict[str, Any]]:
        return dict(self.page.evaluate(_PANEL_JS, layout_panels(self.layout)))

    def save(self, name: str) -> np.ndarray:
        """The page as RGB, also saved as tests/screenshots/name.png.

        Through the DevTools protocol: Playwright's page.screenshot waits for a quiet page
        and takes 3-12 s a shot while the app plots 1 kHz live data; this is one frame."""
        if self._cdp is None:
            self._cdp = self.page.context.new_cdp_session(self.page)
        png = base64.b64decode(self._cdp.send("Page.captureScreenshot", {"format": "png"})["data"])
        (SCREENSHOTS / f"{name}.png").write_bytes(png)
        return png_array(png)

    def shot(self, panel_id: str, name: str) -> np.ndarray:
        """The panel's body (below its header) in a screenshot of the page (see :meth:`save`),
        saved as name.png (the page as name_page.png)."""
        from PIL import Image

        x, y, w, h = (round(v) for v in self.panels()[panel_id]["body"])
        img = self.save(f"{name}_page")[y : y + h, x : x + w]
        Image.fromarray(img.astype(np.uint8)).save(SCREENSHOTS / f"{name}.png")
        return img


@pytest.fixture(scope="module")
def chromium() -> Iterator[Any]:
    require_browser()
    from playwright.sync_api import sync_playwright

    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(chromium_path()), args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


def open_page(browser: Any, url: str, layout: dict[str, Any]) -> Page:
    page = browser.new_page(viewport=VIEWPORT)
    view = Page(page, layout)
    page.on("pageerror", lambda e: view.errors.append(str(e)))

    def on_console(msg: Any) -> None:
        if msg.type == "error" and not any(p.search(msg.text) for p in ALLOWED_CONSOLE_ERRORS):
            view.console_errors.append(msg.text)

    page.on("console", on_console)
    page.goto(url)
    return view


def run_cli(args: list[str], stderr: Any = subprocess.PIPE) -> subprocess.Popen[str]:
    """``python -m hfpc ARGS`` with this checkout's src first, stdout unbuffered."""
    env = {
        **os.environ,
        "PYTHONUNBUFFERED": "1",
        "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", ""),
    }
    cmd = [sys.executable, "-m", "hfpc", *args]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=stderr, text=True)


# --- the log file ------------------------------------------------------------------------


@dataclass(frozen=True)
class FileCase:
    """An episode the file tests open: its preset, its joints, the plot paths its layout must
    have (each checked against the log with the rest)."""

    preset: str
    joints: int
    plotted: tuple[str, ...]


FILE_CASES = (
    FileCase("paper", 2, ("q[1]", "tau[1]", "unknown_torque[1]")),
    FileCase("redundant", 3, ("q[2]", "tau[2]", "unknown_torque[2]", "nn_out[2]", "null_error[0]",
                              "null_error[1]", "null_error[2]", "tool_angle")),
)  # fmt: skip


@dataclass
class FileView:
    case: FileCase
    view: Page
    states: dict[str, np.ndarray]
    index: int
    """The sample shown at the seek time: the last at or before it."""
    lengths: tuple[float, ...]
    """The arm's link lengths [m] (the plant's, as /tf and /scene draw them)."""


@pytest.fixture(scope="module", params=FILE_CASES, ids=[c.preset for c in FILE_CASES])
def file_view(request: pytest.FixtureRequest, chromium: Any,
              tmp_path_factory: pytest.TempPathFactory) -> Iterator[FileView]:  # fmt: skip
    case: FileCase = request.param
    name = case.preset
    data = tmp_path_factory.mktemp(f"browser-file-{name}")
    proc = run_cli(["run", name, "--duration", DURATION_S, "--video", "--no-plot",
                    "--out", str(data), "--name", name])  # fmt: skip
    out, err = proc.communicate(timeout=120)
    if proc.returncode != 0 and "offscreen rendering unavailable" in err:
        require(f"--video needs headless GL (EGL or OSMesa): {err.strip().splitlines()[-1]}")
    assert proc.returncode == 0, err
    source = layout_path(case.joints)
    shutil.copy(source, data / source.name)
    layout = json.loads(source.read_text())
    states = read_states(data / f"{name}.mcap")
    assert states["q"].shape[1] == case.joints
    index = int(np.searchsorted(states["log_time"], round(SEEK_S * 1e9), side="right")) - 1
    lengths = build_plant(preset(name)).lengths
    with static_server(app_dir(), data) as server:
        view = open_page(chromium, file_url(server, f"{name}.mcap", source.name, SEEK_S), layout)
        try:
            yield FileView(case, view, states, index, lengths)
        finally:
            view.save(f"file_{name}_page")
            view.page.close()


def _legend_expected(fv: FileView) -> dict[str, dict[str, float]]:
    out = {}
    for pid, rows in plot_paths(fv.view.layout).items():
        out[pid] = {}
        for label, (key, i) in rows.items():
            a = fv.states[key][fv.index]
            out[pid][label] = float(a if i is None else a[i])
    return out


def _legend_errors(panels: dict[str, Any], expected: dict[str, dict[str, float]]) -> list[str]:
    errors = []
    for pid, rows in expected.items():
        shown = dict(map(tuple, panels.get(pid, {}).get("legend", [])))
        for label, want in rows.items():
            text = shown.get(label)
            try:
                got = float(text)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                errors.append(f"{pid} {label}: shown {text!r}, log {want!r}")
                continue
            if abs(got - want) > display_tolerance(text, want):  # type: ignore[arg-type]
                errors.append(f"{pid} {label}: shown {text}, log {want!r}")
    return errors


def test_every_panel_of_the_layout_has_its_title(file_view: FileView) -> None:
    layout = file_view.view.layout
    want = {pid: expected_title(layout["configById"][pid]) for pid in layout_panels(layout)}
    assert set(want) == set(layout["configById"])
    panels = wait_for(
        file_view.view.panels,
        lambda p: {k: v["title"] for k, v in p.items()} == want,
        LOAD_TIMEOUT_S,
    )
    assert {k: v["title"] for k, v in panels.items()} == want


def _rows_outside(panels: dict[str, Any]) -> list[str]:
    """The legend rows drawn (partly) outside their panel's body: a panel too short for its
    legend (the app keeps the rows in the page but they cannot be seen)."""
    out = []
    for pid, p in panels.items():
        _, y, _, h = p["body"]
        out += [f"{pid} {label}: rows {top:.0f}-{bottom:.0f}, body {y:.0f}-{y + h:.0f}"
                for label, top, bottom in p["rows"] if top < y or bottom > y + h]  # fmt: skip
    return out


def test_plot_legends_show_the_logs_values_at_the_seek_time(file_view: FileView) -> None:
    expected = _legend_expected(file_view)
    assert file_view.states["log_time"][file_view.index] == round(SEEK_S * 1e9)
    checked = {p["value"] for pid in expected for p in file_view.view.layout["configById"][pid]["paths"]}
    assert {f"/hfpc/state.{f}" for f in file_view.case.plotted} <= checked
    panels = wait_for(file_view.view.panels, lambda p: not _legend_errors(p, expected), LOAD_TIMEOUT_S)
    assert _legend_errors(panels, expected) == []
    # every legend row is one of the layout's paths, and all of them are shown inside the panel
    for pid, rows in expected.items():
        assert [label for label, _ in panels[pid]["legend"]] == list(rows)
    assert _rows_outside(panels) == []


@dataclass(frozen=True)
class Camera:
    """The 3D panel's camera as the layout sets it: looking along +y (phi 90 deg, theta 0)
    at a target in the x-z plane, so the arm's plane maps to the panel by a scale and a shift:
    world x to the right, world z up, the target at the centre, ``scale`` [px/m] the panel's
    height over the height the vertical field of view spans at the target's distance."""

    target: tuple[float, float]
    """(x, z) [m] of the world point at the panel's centre."""
    distance: float
    fovy: float
    """[deg]"""

    @classmethod
    def of(cls, layout: dict[str, Any]) -> Camera:
        cfg = layout["configById"][ARM_PANEL]
        cam = cfg["cameraState"]
        assert (cfg["followTf"], cam["phi"], cam["thetaOffset"], cam["target"]) == ("world", 90, 0, [0, 0, 0])
        assert cam["perspective"] and cam["targetOffset"][1] == 0, cam
        return cls((cam["targetOffset"][0], cam["targetOffset"][2]), cam["distance"], cam["fovy"])

    def scale(self, height: int) -> float:
        return height / (2.0 * self.distance * math.tan(math.radians(0.5 * self.fovy)))

    def pixel(self, shape: tuple[int, ...], x: float, z: float) -> tuple[int, int]:
        """(row, column) of the world point (x, 0, z) in a panel image of ``shape``."""
        h, w = shape[:2]
        s = self.scale(h)
        return round(0.5 * h - (z - self.target[1]) * s), round(0.5 * w + (x - self.target[0]) * s)


def joint_points(q: np.ndarray, lengths: tuple[float, ...]) -> np.ndarray:
    """(x, z) [m] of each joint and of the tip (hfpc.log.tf: angles add along the chain)."""
    angles = np.cumsum(q)
    steps = np.array(lengths)[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


@dataclass
class Scene:
    """What the 3D panel is expected to show at the seek time, from the log and the geometry."""

    camera: Camera
    points: np.ndarray
    """(x, z) [m] of the joints and the tip."""
    force: float
    """[N]"""

    @classmethod
    def of(cls, fv: FileView) -> Scene:
        return cls(Camera.of(fv.view.layout), joint_points(fv.states["q"][fv.index], fv.lengths),
                   float(fv.states["force"][fv.index]))  # fmt: skip

    def missing(self, img: np.ndarray) -> list[str]:
        """What of the arm, its tip and the force arrow the panel image does not show; [] if all.

        Areas: each colour at least a part of its drawn area at the panel's scale (shading
        and overlaps take some: the tip tracks the reference to ~2 mm, so their spheres are
        counted together). Places: each link's colour around the points 1/4, 1/2 and 3/4
        along it, where /tf puts them (the links' ends are left out: joints, frame axes and
        the arrow are drawn there)."""
        s2 = self.camera.scale(img.shape[0]) ** 2
        c = colour_counts(img)
        lengths = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        sphere = math.pi * ArmGeometry.tip_radius**2  # the tip's and the reference's (the default)
        want = {"link": 0.5 * lengths.sum() * LINK_DIAMETER * s2, "tip+ref": 0.25 * sphere * s2,
                "force": 0.3 * self.force * FORCE_ARROW_SCALE * ARROW_SHAFT_DIAMETER * s2}  # fmt: skip
        got = {"link": c["link"], "tip+ref": c["tip"] + c["ref"], "force": c["force"]}
        out = [f"{k}: {got[k]} px, want > {v:.0f}" for k, v in want.items() if not got[k] > v]
        link = link_pixels(img)
        k = max(2, round(0.25 * LINK_DIAMETER * math.sqrt(s2)))  # the window: half the link's width
        for i, (a, b) in enumerate(zip(self.points[:-1], self.points[1:], strict=True)):
            for f in (0.25, 0.5, 0.75):
                row, col = self.camera.pixel(img.shape, *(a + f * (b - a)))
                if not link[max(0, row - k) : row + k + 1, max(0, col - k) : col + k + 1].any():
                    out.append(f"link {i + 1} at {f} of its length: none at pixel ({row}, {col})")
        return out


def test_3d_panel_draws_each_link_the_tip_and_the_force_arrow(file_view: FileView) -> None:
    scene = Scene.of(file_view)
    name = f"file_{file_view.case.preset}_3d"
    img = wait_for(lambda: file_view.view.shot(ARM_PANEL, name), lambda i: not scene.missing(i),
                   LOAD_TIMEOUT_S, poll=0.5)  # fmt: skip
    assert scene.missing(img) == [], colour_counts(img)


def _frame_shown(img: np.ndarray) -> bool:
    # the side camera's frame: a black sky and a dark floor over a good part of the panel,
    # which is light grey when it shows no image
    dark = np.count_nonzero(img.max(axis=2) < 60)
    return dark > 0.2 * img.shape[0] * img.shape[1] and float(img.std()) > 20.0


def test_image_panel_shows_a_camera_frame(file_view: FileView) -> None:
    name = f"file_{file_view.case.preset}_image"
    img = wait_for(lambda: file_view.view.shot("Image!hfpccamera", name), _frame_shown,
                   LOAD_TIMEOUT_S, poll=0.5)  # fmt: skip
    dark = np.count_nonzero(img.max(axis=2) < 60) / (img.shape[0] * img.shape[1])
    assert _frame_shown(img), f"dark fraction {dark:.2f}, std {img.std():.1f}"
    counts = colour_counts(img)
    assert counts["tip"] > 100, counts  # MuJoCo's arm is orange


def test_no_page_errors(file_view: FileView) -> None:
    # after the page has loaded, seeked and drawn (the tests above waited for that; alone,
    # this one waits for the legends and the 3D panel itself)
    expected = _legend_expected(file_view)
    wait_for(file_view.view.panels, lambda p: not _legend_errors(p, expected), LOAD_TIMEOUT_S)
    view, scene = file_view.view, Scene.of(file_view)
    wait_for(lambda: view.shot(ARM_PANEL, f"errors_{file_view.case.preset}_3d"),
             lambda i: not scene.missing(i), LOAD_TIMEOUT_S, poll=0.5)  # fmt: skip
    assert view.errors == []
    assert view.console_errors == []


# --- live ----------------------------------------------------------------------------------

LIVE_DURATION_S = "3600"
# The learning preset: every plotted value keeps changing for the whole run (the literal
# paper's |W^| moves only while the tip is off the wall, before t = 9 s), so the checks may
# start at any time.
"""The longest episode a scenario allows: paced at real time it outlasts the checks on any
machine, however slow or loaded (they take ~25 s here, minutes on a slow one); the test
stops the run with SIGTERM when the checks are done, so no check races the episode's end."""


def _live_port(proc: subprocess.Popen[str], timeout: float) -> int:
    lines: queue.Queue[str | None] = queue.Queue()

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            break
        if line is None:
            break
        seen.append(line)
        m = re.match(r"live: ws://127\.0\.0\.1:(\d+)\b", line)
        if m:
            return int(m[1])
    raise AssertionError(f"no 'live: ws://127.0.0.1:PORT' line on stdout: {seen}")


def _legend_numbers(panels: dict[str, Any]) -> dict[tuple[str, str], float] | None:
    out = {}
    for pid, p in panels.items():
        for label, text in p["legend"]:
            try:
                out[(pid, label)] = float(text)
            except (TypeError, ValueError):
                return None
    return out or None


def _pixels_changed(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.count_nonzero(np.abs(b - a).max(axis=2))) if a.shape == b.shape else a.size


def test_live_plots_fill_and_the_arm_moves(chromium: Any, tmp_path: Path) -> None:
    with (tmp_path / "stderr.txt").open("w") as stderr:
        args = ["run", "learning", "--live", "--port", "0", "--rate", "1", "--duration", LIVE_DURATION_S,
                "--no-plot", "--out", str(tmp_path / "out"), "--name", "live"]  # fmt: skip
        proc = run_cli(args, stderr=stderr)
    try:
        port = _live_port(proc, 60.0)
        shutil.copy(LAYOUT, tmp_path / "hfpc.json")
        layout = json.loads(LAYOUT.read_text())
        n_rows = sum(len(r) for r in plot_paths(layout).values())
        with static_server(app_dir(), tmp_path) as server:
            view = open_page(chromium, live_url(server, port, "hfpc.json"), layout)
            try:
                # the plots fill: every legend row gets a number, then every one changes
                def numbers() -> dict[tuple[str, str], float] | None:
                    return _legend_numbers(view.panels())

                first = wait_for(numbers, lambda v: v is not None and len(v) == n_rows, LOAD_TIMEOUT_S)
                assert first is not None and len(first) == n_rows, view.panels()

                def changed(v: dict[tuple[str, str], float] | None) -> list[str]:
                    return sorted(f"{k[0]} {k[1]}" for k in first if v is not None and v.get(k) != first[k])

                then = wait_for(numbers, lambda v: len(changed(v)) == n_rows, 30.0)
                assert len(changed(then)) == n_rows, f"changed: {changed(then)} of {sorted(first)}"

                # the 3D panel moves: a later screenshot of it differs
                a = view.shot(ARM_PANEL, "live_3d_a")
                assert colour_counts(a)["link"] > 2000, colour_counts(a)
                b = wait_for(lambda: view.shot(ARM_PANEL, "live_3d_b"),
                             lambda img: _pixels_changed(a, img) > 200, 30.0, poll=0.5)  # fmt: skip
                assert _pixels_changed(a, b) > 200, f"{_pixels_changed(a, b)} pixels changed in the 3D panel"
                assert colour_counts(b)["link"] > 2000, colour_counts(b)
                assert proc.poll() is None, f"the live run exited with {proc.returncode} during the checks"
                assert view.errors == []
                assert view.console_errors == []
            finally:
                view.page.close()
    finally:
        if proc.poll() is None:
            proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()


def test_display_tolerance_is_half_the_last_digit() -> None:
    assert math.isclose(display_tolerance("12.14", 12.137), 0.005)
    assert math.isclose(display_tolerance("1.5e-3", 1.5e-3), 0.05e-3)
    assert display_tolerance("12.137221401592486", 12.137221401592486) == 4 * np.spacing(12.137221401592486)
