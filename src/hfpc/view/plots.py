"""The paper's Figures 1-5 and Fig. 6 (the network's output against the unknown torque it
must cancel, and |W^|; not in the paper), from an episode's series: its log read back, or
the rows the episode kept (the same names, :mod:`hfpc.sim.record`; the same figures). The
joint figures draw every joint of the series (n = its q's columns); a redundant arm (n > 2)
also gets :data:`REDUNDANCY_FIGURES` (:func:`figures`).

Uses matplotlib's object API with the Agg canvas (no pyplot, no display, no
global figure registry: each figure is freed once saved).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hfpc.errors import HfpcError
from hfpc.safe_files import Folder

States = dict[str, np.ndarray]
"""Series by name (:mod:`hfpc.sim.record`): t (N,) [s], x (N, 2) [m], q (N, n) [rad], force
(N,) [N]..."""
Draw = Callable[[Figure, States], None]
"""Draws one figure of a series into an empty Figure."""
DPI = 120
"""Resolution of the saved PNGs [dots per inch]."""
SIZE = (7.0, 4.5)
"""Figure width and height [inches]."""
MARGINS = {"left": 0.14, "right": 0.975, "bottom": 0.11, "top": 0.91, "hspace": 0.25}
"""Axes edges as fractions of the figure, and the gap between stacked axes as a fraction of
their height, the same for every figure: room for seven-character tick labels beside a y
label, the time axis' two lines below, the title above, an offset text ("1e-12") between
stacked axes."""
PNG = {"compress_level": 1}
"""PIL's PNG options: zlib level 1 (lossless, as every level; the files are about 12 % larger
than at PIL's default, 6)."""


def _fig1(fig: Figure, s: States) -> None:
    ax2, ax1 = fig.subplots(2, 1, sharex=True)
    ax2.plot(s["t"], s["x"][:, 1], label="$x_2$")
    ax2.plot(s["t"], s["x_des"][:, 1], "--", label="$x_{2s}$ (desired)")
    ax2.set_ylabel("$x_2$ [m]")
    ax2.legend(loc="best")
    ax1.plot(s["t"], s["x"][:, 0], label="$x_1$")
    ax1.plot(s["t"], s["x_des"][:, 0], "--", label="$x_1$ reference")
    ax1.set_ylabel("$x_1$ [m]")
    ax1.set_xlabel("time [s]")
    ax1.legend(loc="best")


def _fig2(fig: Figure, s: States) -> None:
    ax: Axes = fig.subplots()
    ax.plot(s["t"], s["force"] - s["force_des"])
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("$F - F_s$ [N]")


def _fig3(fig: Figure, s: States) -> None:
    ax: Axes = fig.subplots()
    ax.plot(s["t"], s["force"], label="$F$ (actual)")
    ax.plot(s["t"], s["force_des"], "--", label="$F_s$ (desired)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.legend(loc="best")


def joints(s: States) -> int:
    """The arm's joints in the series ``s``: the columns of its q."""
    return int(s["q"].shape[1])


def _joint_series(name: str, unit: str) -> Draw:
    """Joint field ``name`` [unit] over time, one line per joint."""
    sym = {"q": "q", "qd": r"\dot q"}[name]

    def draw(fig: Figure, s: States) -> None:
        ax: Axes = fig.subplots()
        for j in range(joints(s)):
            ax.plot(s["t"], s[name][:, j], label=f"${sym}_{j + 1}$")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"${sym}$ [{unit}]")
        ax.legend(loc="best")

    return draw


def _fig6(fig: Figure, s: States) -> None:
    """nn_out against the unknown torque u, per joint (one axes each), and |W^| over time."""
    n = joints(s)
    *per_joint, axw = fig.subplots(n + 1, 1, sharex=True)
    small = {"fontsize": 8} if n > 2 else {}  # the labels of more stacked axes would overlap
    for j, ax in enumerate(per_joint):
        ax.plot(s["t"], s["unknown_torque"][:, j], label=f"$u_{j + 1}$ (unknown torque)")
        ax.plot(s["t"], s["nn_out"][:, j], "--", label=f"$(\\hat W^T \\zeta)_{j + 1}$ (network)")
        ax.set_ylabel(f"joint {j + 1} [N m]", **small)
        ax.legend(loc="upper right", fontsize=7)
    axw.plot(s["t"], s["w_norm"], color="C2")
    axw.set_ylabel(r"$|\hat W|$")
    axw.set_xlabel("time [s]")


def _null_norm(s: States) -> np.ndarray:
    """|H- (dq - dq_s)| per step [rad/s]: the Euclidean norm of the null_error row."""
    return np.asarray(np.linalg.norm(s["null_error"], axis=1))


def _fig_redundancy(fig: Figure, s: States) -> None:
    """|H- (dq - dq_s)| over time (log y: it should fall by orders), and the self-motion:
    the centring measure and the tool angle over time."""
    axe, axc, axa = fig.subplots(3, 1, sharex=True)
    norm = _null_norm(s)
    axe.plot(s["t"], norm, color="C3")
    if (norm[np.isfinite(norm)] > 0.0).any():  # a log axis of no positive value warns
        axe.set_yscale("log")
    axe.set_ylabel(r"$|H^-(\dot q - \dot q_s)|$" + "\n[rad/s]", fontsize=8)
    axc.plot(s["t"], s["centring"], color="C0")
    axc.set_ylabel("$|q - q_c|^2/2$\n[rad$^2$]", fontsize=8)
    axa.plot(s["t"], s["tool_angle"], color="C2")
    axa.set_ylabel("$1^T(q - q_c)$\n[rad]", fontsize=8)
    axa.set_xlabel("time [s]")


FIGURES: tuple[tuple[str, str, Draw], ...] = (
    ("fig1_trajectory.png", "Fig. 1. End-effector trajectory tracking", _fig1),
    ("fig2_force_error.png", "Fig. 2. Force tracking error", _fig2),
    ("fig3_force.png", "Fig. 3. Desired and actual force tracking", _fig3),
    ("fig4_joint_trajectory.png", "Fig. 4. Joint trajectory with proposed controller",
     _joint_series("q", "rad")),
    ("fig5_joint_velocity.png", "Fig. 5. Joint velocity", _joint_series("qd", "rad/s")),
    ("fig6_network.png", "Fig. 6. Network output against the unknown torque u, and |W^|", _fig6),
)  # fmt: skip
"""(file name, title after the paper's caption, drawing function) per figure of every episode."""

REDUNDANCY_FIGURES: tuple[tuple[str, str, Draw], ...] = (
    ("fig_redundancy.png", "Redundancy: null-space velocity error and self-motion", _fig_redundancy),
)
"""The figures of a redundant arm's episode (more than two joints) after FIGURES."""


def figures(states: States) -> tuple[tuple[str, str, Draw], ...]:
    """The figures of the series ``states``: FIGURES, and REDUNDANCY_FIGURES for more than two
    joints."""
    return FIGURES + REDUNDANCY_FIGURES if joints(states) > 2 else FIGURES


def draw_figure(states: States, title: str, draw: Draw) -> Figure:
    """One figure of :func:`figures` drawn from ``states`` (as :func:`hfpc.log.reader.read_states`
    or :func:`hfpc.sim.record.series` returns them), titled ``title``."""
    fig = Figure(figsize=SIZE)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(**MARGINS)
    draw(fig, states)
    fig.suptitle(title)
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
    return fig


def draw_figures(states: States) -> Iterator[tuple[str, Figure]]:
    """Each figure of :func:`figures` drawn from ``states``: (file name, Figure), one at a time."""
    for name, title, draw in figures(states):
        yield name, draw_figure(states, title, draw)


def plot_paper_figures(log_path: Path, out_dir: Path, *, recover: bool = False,
                       follow_link: bool = False) -> list[Path]:
    """Write Figures 1-6 (and a redundant arm's, :func:`figures`) as PNG into ``out_dir``
    (created if missing); return their paths.

    recover=True reads an unclosed ``.part`` log up to its last complete chunk.
    follow_link: see :func:`plot_states`.
    """
    from hfpc.log.reader import read_states  # drawing an episode's kept rows needs no reader

    states = read_states(Path(log_path), recover=recover)
    if len(states["t"]) == 0:
        raise HfpcError(f"log '{log_path}' has no /hfpc/state messages to plot")
    return plot_states(states, out_dir, follow_link=follow_link)


def plot_states(states: States, out_dir: Path, *, follow_link: bool = False) -> list[Path]:
    """Figures 1-6 of the series ``states`` (:data:`States`) into ``out_dir``, and a redundant
    arm's (:func:`figures`).

    All or nothing: each PNG is written under a temporary name and all are renamed into
    place once all are written (:class:`hfpc.safe_files.Folder`), so a full disk leaves the
    folder as it was. ``out_dir`` may be a link only with follow_link (a folder the user
    named); an existing PNG, or a link in its place, is replaced, never written through.
    """

    def save(title: str, draw: Draw) -> Callable[[BinaryIO], None]:
        def write(f: BinaryIO) -> None:
            fig = draw_figure(states, title, draw)
            fig.savefig(f, format="png", dpi=DPI, pil_kwargs=PNG)
            fig.clear()
        return write

    with Folder(Path(out_dir), what="the figures folder", follow_link=follow_link, create=True) as folder:
        return folder.replace_all([(name, save(title, draw)) for name, title, draw in figures(states)])
