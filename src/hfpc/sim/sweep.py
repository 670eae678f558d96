"""Parameter sweeps: a cartesian grid over scenario fields x presets x controllers.

Every grid key and value is validated (and every grid point built as a
:class:`~hfpc.scenario.Scenario`) before any episode runs. The grid's points
are crossed with presets (:mod:`hfpc.presets`) and controllers. Episodes run
serially, in worker processes started fresh (:mod:`hfpc.sim.pool`: MuJoCo's
control callback is process-global, so one episode per process at a time) or on
a dask.distributed cluster. Rows come back in grid order whatever the order of
completion, so serial, parallel and dask sweeps give identical tables.

Precedence: grid value > controller > ``--set`` > preset.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import math
import os
import re
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, BinaryIO, Final

from hfpc.errors import ConfigError, StorageError
from hfpc.presets import PRESETS, preset
from hfpc.safe_files import check_path
from hfpc.scenario import CONTROLLERS, FIELDS, Scenario, coerce, label
from hfpc.sim import compiled
from hfpc.sim.metrics import Metrics
from hfpc.sim.verdict import FIELDS as VERDICT_FIELDS

RESERVED = ("name", "controller")
"""Scenario fields a grid may not set (``controller`` comes from --controllers)."""
METRIC_FIELDS = tuple(f.name for f in fields(Metrics))

Value = float | int | str | bool


@dataclass(frozen=True)
class GridAxis:
    """One swept scenario field and its values (already coerced to the field's type)."""

    name: str
    values: tuple[Value, ...]


@dataclass(frozen=True)
class EpisodeSpec:
    """One sweep episode: its position in the grid, label and full scenario."""

    index: int
    point: tuple[Value, ...]
    preset: str
    controller: str
    scenario: Scenario
    log_path: Path | None = None
    overwrite: bool = False
    """Replace the log at log_path if one is there (``hfpc sweep --force``)."""


Row = dict[str, Value]


def parse_grid(text: str) -> tuple[str, list[str]]:
    """``"key=v1,v2,..."`` -> (key, [v1, v2, ...]) as text; one-line ConfigError otherwise."""
    key, sep, rest = text.partition("=")
    key = key.strip().replace("-", "_")
    if not sep or not key:
        raise ConfigError(f"--grid must look like name=v1,v2,..., got {text!r}")
    values = [v.strip() for v in rest.split(",")]
    if rest.strip() == "" or any(v == "" for v in values):
        raise ConfigError(f"--grid {key} must list one or more comma-separated values, got {rest!r}")
    return key, values


def parse_set(text: str) -> tuple[str, str]:
    """``"key=value"`` -> (key, value) as text."""
    key, sep, value = text.partition("=")
    key = key.strip().replace("-", "_")
    if not sep or not key or value.strip() == "":
        raise ConfigError(f"--set must look like name=value, got {text!r}")
    return key, value.strip()


def make_axes(base: Scenario, grid: Sequence[tuple[str, Sequence[Any]]]) -> tuple[GridAxis, ...]:
    """Validate keys and values one by one against ``base``; unknown keys list the allowed ones."""
    allowed = sorted(k for k in FIELDS if k not in RESERVED)
    seen: set[str] = set()
    axes = []
    for key, raw in grid:
        if key in RESERVED:
            raise ConfigError(
                f"--grid {key} is not allowed (use --controllers for controllers); "
                f"allowed: {', '.join(allowed)}"
            )
        if key not in FIELDS:
            raise ConfigError(f"unknown sweep parameter {key!r}; allowed: {', '.join(allowed)}")
        if key in seen:
            raise ConfigError(f"--grid {key} is given twice; give each parameter once")
        seen.add(key)
        if len(raw) == 0:
            raise ConfigError(f"--grid {key} must list one or more values, got none")
        values = tuple(coerce(FIELDS[key], v) for v in raw)
        for v in values:
            base.with_overrides({key: v})  # range checks, one-line message naming the field
        axes.append(GridAxis(key, values))
    return tuple(axes)


def parse_list(flag: str, text: str, allowed: Sequence[str]) -> tuple[str, ...]:
    """``"paper,model"`` -> names checked against ``allowed`` (no duplicates, at least one)."""
    names = tuple(c.strip() for c in text.split(","))
    if text.strip() == "" or any(c == "" for c in names):
        raise ConfigError(f"{flag} must list one or more of {', '.join(allowed)}, got {text!r}")
    for c in names:
        if c not in allowed:
            raise ConfigError(f"{flag} must list names from {', '.join(allowed)}, got {c!r}")
    if len(set(names)) != len(names):
        raise ConfigError(f"{flag} lists a name twice, got {text!r}")
    return names


def parse_controllers(text: str) -> tuple[str, ...]:
    """``--controllers`` as validated controller names."""
    return parse_list("--controllers", text, CONTROLLERS)


def parse_presets(text: str) -> tuple[str, ...]:
    """``--preset`` as validated preset names."""
    return parse_list("--preset", text, sorted(PRESETS))


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.=_-]+", "_", text)


def build_episodes(
    overrides: dict[str, Value],
    axes: Sequence[GridAxis],
    presets: Sequence[str],
    controllers: Sequence[str],
    mcap_dir: Path | None = None,
    overwrite: bool = False,
) -> list[EpisodeSpec]:
    """The grid's episodes in a fixed order (grid points in row-major order, then presets,
    then controllers); every scenario is built (and so validated) here. ``overrides``
    (``--set``) apply to every preset before the controller and the grid point; overwrite:
    each episode replaces its log in ``mcap_dir`` if one is there."""
    if not controllers:
        raise ConfigError("--controllers must list one or more controllers, got none")
    bases = {p: preset(p).with_overrides(overrides) for p in presets}
    episodes: list[EpisodeSpec] = []
    for point in itertools.product(*(a.values for a in axes)):
        for p in presets:
            for c in controllers:
                over: dict[str, Value] = {"controller": c}
                over.update({a.name: v for a, v in zip(axes, point, strict=True)})
                try:
                    scenario = bases[p].with_overrides(over)
                except ConfigError as exc:
                    where = ", ".join(f"{a.name}={v}" for a, v in zip(axes, point, strict=True))
                    raise ConfigError(f"grid point {where or '(base)'} with {p}/{c}: {exc}") from None
                idx = len(episodes)
                log = None
                if mcap_dir is not None:
                    parts = [f"{a.name}={v}" for a, v in zip(axes, point, strict=True)]
                    log = mcap_dir / _slug(f"{idx:04d}-{p}-{c}-{'-'.join(parts)}.mcap")
                episodes.append(EpisodeSpec(idx, tuple(point), p, c, scenario, log, overwrite))
    return episodes


_EPISODE_LOCK = threading.Lock()
"""One episode at a time per process: MuJoCo's control callback is process-global."""


MAX_EPISODES = 10_000
"""Most episodes one sweep may have (grid points x presets x controllers)."""


def run_one(ep: EpisodeSpec) -> tuple[int, dict[str, Any]]:
    """Run one episode (in whatever process) -> (index, Metrics as a dict). Never raises."""
    idx, metrics, _signal = run_spec(ep)
    return idx, metrics


_STOPPED: list[int] = []
"""The signal that stopped an episode of this process: no later episode starts here (a
worker stopped by the sweep's SIGTERM does not go on with episodes already queued to it)."""


def run_spec(ep: EpisodeSpec) -> tuple[int, dict[str, Any], int | None]:
    """run_one, and the signal (SIGINT / SIGTERM) that interrupted the episode, if one did."""
    from hfpc.sim.episode import run_episode

    with _EPISODE_LOCK:
        if _STOPPED:
            return ep.index, failed_row("not run: the sweep was stopped"), _STOPPED[0]
        try:
            result = run_episode(ep.scenario, log_path=ep.log_path, overwrite=ep.overwrite, record=False)
            if result.stop_signal is not None:
                _STOPPED.append(result.stop_signal)
            return ep.index, {**result.metrics.to_dict(), **result.verdict.to_dict()}, result.stop_signal
        except Exception as exc:  # building the sim or opening the log failed
            why = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            return ep.index, failed_row(why), None


def failed_row(reason: str) -> dict[str, Any]:
    """The metrics of an episode that did not run or whose process ended (status "error")."""
    out: dict[str, Any] = {k: math.nan for k in METRIC_FIELDS}
    out.update(status="error", reason=reason, steps=0, t_end=0.0, tracking="failed",
               tracking_reason=f"the episode did not run: {reason}")
    return out


def _progress(total: int, quiet: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, file=sys.stderr, unit="ep", disable=quiet or not sys.stderr.isatty())


def run_serial(episodes: Sequence[EpisodeSpec], quiet: bool = False) -> list[dict[str, Any]]:
    """Episodes one after another in this process, in order. An episode interrupted by
    SIGINT / SIGTERM stops the sweep (KeyboardInterrupt / Terminated)."""
    import signal

    from hfpc.errors import Terminated

    out = []
    _STOPPED.clear()
    try:
        with _progress(len(episodes), quiet) as bar:
            for ep in episodes:
                _idx, metrics, stopped = run_spec(ep)
                if stopped is not None:
                    raise Terminated() if stopped == signal.SIGTERM else KeyboardInterrupt()
                out.append(metrics)
                bar.update(1)
    finally:
        _STOPPED.clear()  # this process runs later sweeps
    return out


def pool_size(workers: int | None, n_episodes: int) -> int:
    """The processes a parallel sweep starts: ``workers`` (default os.cpu_count()), at most
    the core count and the episode count."""
    cores = os.cpu_count() or 1
    return max(1, min(workers or cores, cores, n_episodes))


def run_parallel(
    episodes: Sequence[EpisodeSpec], workers: int | None = None, quiet: bool = False
) -> list[dict[str, Any]]:
    """Episodes in :func:`pool_size` worker processes (:mod:`hfpc.sim.pool`), results in order.

    However the sweep ends (SIGINT, SIGTERM to this process or to any of its workers, to
    one or to all of them, an error), every worker is stopped and reaped before this
    returns or raises.
    """
    from hfpc.sim.pool import run_pool

    compiled.ensure(quiet=quiet)  # here, once: the workers then load the compiled step from its cache
    with _progress(len(episodes), quiet) as bar:
        results = run_pool(episodes, pool_size(workers, len(episodes)), lambda: bar.update(1), failed_row)
    return [results[ep.index] for ep in episodes]


_DASK_ADDRESS = re.compile(
    r"^(?:(?:tcp|tls|ws|wss|ucx)://)?(?:[A-Za-z0-9](?:[A-Za-z0-9.-]{0,251}[A-Za-z0-9])?|\[[0-9A-Fa-f:.]+\])"
    r":(\d{1,5})$"
)


def check_dask_address(address: str) -> str:
    """A dask scheduler address, ``[tcp|tls|ws|wss|ucx://]host:port``, or a one-line ConfigError."""
    m = _DASK_ADDRESS.match(address)
    if m is None or not 1 <= int(m.group(1)) <= 65535:
        raise ConfigError(
            f"--dask must be a scheduler address like tcp://127.0.0.1:8786 (host:port, port 1..65535), "
            f"got {address!r}"
        )
    return address


def run_dask(episodes: Sequence[EpisodeSpec], address: str, quiet: bool = False) -> list[dict[str, Any]]:
    """Episodes on the dask.distributed scheduler at ``address``, results in order."""
    check_dask_address(address)
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ConfigError(
            "--dask needs dask.distributed: pip install 'hfpc[dask]' (or 'dask[distributed]')"
        ) from None
    results: dict[int, dict[str, Any]] = {}
    try:
        client = Client(address, timeout=10)
    except Exception as exc:  # OSError / TimeoutError when unreachable, ValueError when malformed
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(f"--dask cannot reach a scheduler at {address!r}: {why}") from None
    try:
        futures = client.map(run_one, list(episodes), pure=False)
        with _progress(len(episodes), quiet) as bar:
            for fut in as_completed(futures):
                idx, metrics = fut.result()
                results[idx] = metrics
                bar.update(1)
    finally:
        client.close()
    return [results[ep.index] for ep in episodes]


def rows(
    axes: Sequence[GridAxis], episodes: Sequence[EpisodeSpec], metrics: Sequence[dict[str, Any]]
) -> list[Row]:
    """One row per episode: grid values, preset, controller, the tracking verdict, every
    Metrics field, the verdict's reason."""
    out = []
    for ep, m in zip(episodes, metrics, strict=True):
        row: Row = {a.name: v for a, v in zip(axes, ep.point, strict=True)}
        row["preset"] = ep.preset
        row["controller"] = ep.controller
        row.update({k: m[k] for k in (*METRIC_FIELDS, *VERDICT_FIELDS)})
        out.append(row)
    return out


def columns(axes: Sequence[GridAxis]) -> list[str]:
    tracking, reason = VERDICT_FIELDS
    return [a.name for a in axes] + ["preset", "controller", tracking, *METRIC_FIELDS, reason]


def csv_text(table: Sequence[Row], cols: Sequence[str]) -> str:
    """CSV with full-precision numbers (repr), one row per episode."""
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(cols)
    for row in table:
        w.writerow([_csv_cell(row[c]) for c in cols])
    return buf.getvalue()


def _csv_cell(v: Value) -> str:
    return repr(v) if isinstance(v, float) else str(v)


def _md_cell(v: Value) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v).replace("|", "\\|")


def markdown(table: Sequence[Row], cols: Sequence[str]) -> str:
    """A GitHub Markdown table (numbers to 4 significant digits)."""
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    lines += ["| " + " | ".join(_md_cell(r[c]) for c in cols) + " |" for r in table]
    return "\n".join(lines) + "\n"


def heatmaps(
    target: Path | BinaryIO,
    axes: Sequence[GridAxis],
    labels: Sequence[str],
    table: Sequence[Row],
    metric: str = "force_rms_late",
    title: str = "late (t >= 2 s) RMS force error [N]",
) -> Path | BinaryIO | None:
    """One panel per :func:`panel` label (controller, or preset/controller when the sweep
    has several presets): ``metric`` over the first two grid axes (the mean over any
    further axes), log colour scale shared by all panels; cells of episodes that did not
    complete are marked x, of episodes that tracked poorly (a degraded or failed verdict) !;
    saved as PNG to ``target`` (a path or a binary file); returns ``target``, or None
    (nothing written) when the grid has no axis."""
    if not axes:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import LogNorm

    ax0 = axes[0]
    ax1 = axes[1] if len(axes) > 1 else None
    ny = len(ax1.values) if ax1 is not None else 1
    grids: dict[str, Any] = {}
    failed: dict[str, Any] = {}
    poorly: dict[str, Any] = {}
    several = len({r["preset"] for r in table}) > 1
    controllers = labels
    for c in controllers:
        acc = np.zeros((ny, len(ax0.values)))
        cnt = np.zeros_like(acc)
        bad = np.zeros(acc.shape, dtype=bool)
        poor = np.zeros(acc.shape, dtype=bool)
        for r in table:
            if panel(r, several) != c:
                continue
            i = ax0.values.index(r[ax0.name])
            j = ax1.values.index(r[ax1.name]) if ax1 is not None else 0
            v = float(r[metric])
            if r["status"] != "completed" or not math.isfinite(v):
                bad[j, i] = True
            elif r["tracking"] in ("degraded", "failed"):
                poor[j, i] = True
            if math.isfinite(v):
                acc[j, i] += v
                cnt[j, i] += 1
        with np.errstate(invalid="ignore", divide="ignore"):
            grids[c] = np.where(cnt > 0, acc / np.maximum(cnt, 1), np.nan)
        failed[c] = bad
        poorly[c] = poor
    finite = np.concatenate([g[np.isfinite(g) & (g > 0)] for g in grids.values()])
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (1e-3, 1.0)
    if hi <= lo:
        lo, hi = lo / 2, hi * 2
    fig, panels = plt.subplots(
        1, len(controllers), figsize=(3.2 * len(controllers) + 1.0, 3.0 + 0.15 * ny), squeeze=False,
        constrained_layout=True,
    )
    im = None
    for k, c in enumerate(controllers):
        ax = panels[0, k]
        im = ax.imshow(grids[c], origin="lower", aspect="auto", cmap="viridis", norm=LogNorm(lo, hi))
        for j in range(ny):
            for i in range(len(ax0.values)):
                v = grids[c][j, i]
                mark = "x " if failed[c][j, i] else "! " if poorly[c][j, i] else ""
                txt = mark + (f"{v:.3g}" if math.isfinite(v) else "-")
                ax.text(i, j, txt, ha="center", va="center", fontsize=7,
                        color="w" if math.isfinite(v) else "k")
        ax.set_xticks(range(len(ax0.values)), [f"{v:g}" if isinstance(v, float) else str(v)
                                               for v in ax0.values], fontsize=7)
        ax.set_xlabel(label(ax0.name), fontsize=8)
        if ax1 is not None:
            ax.set_yticks(range(ny), [f"{v:g}" if isinstance(v, float) else str(v) for v in ax1.values],
                          fontsize=7)
            if k == 0:
                ax.set_ylabel(label(ax1.name), fontsize=8)
        else:
            ax.set_yticks([])
        ax.set_title(c, fontsize=9)
    extra = f" (mean over {', '.join(a.name for a in axes[2:])})" if len(axes) > 2 else ""
    fig.suptitle(title + extra + "; x = did not complete, ! = tracked poorly", fontsize=9)
    if im is not None:
        fig.colorbar(im, ax=panels[0, :].tolist(), shrink=0.9, label=metric + " [N]")
    try:
        fig.savefig(target, dpi=110, format="png")
    finally:
        plt.close(fig)
    return target


def panel(row: Row, several_presets: bool) -> str:
    """The heatmap panel of a row: its controller, prefixed by its preset when there are several."""
    return f"{row['preset']}/{row['controller']}" if several_presets else str(row["controller"])


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep: the table (grid order) and the files written."""

    axes: tuple[GridAxis, ...]
    presets: tuple[str, ...]
    controllers: tuple[str, ...]
    table: list[Row]
    files: list[Path]
    workers: int = 1
    """Processes the episodes ran in (1 serially; 0 on dask)."""

    @property
    def n_failed(self) -> int:
        return sum(1 for r in self.table if r["status"] != "completed")

    def n_tracking(self, level: str) -> int:
        """Episodes whose tracking verdict is ``level``."""
        return sum(1 for r in self.table if r["tracking"] == level)


RESULT_FILES: Final = ("results.csv", "results.md", "heatmap.png")
"""What a finished sweep leaves in its folder (beside mcap/ with --mcap)."""

BeforeStart = Callable[[Sequence[EpisodeSpec], int], None]
"""Called with the episodes and the process count once the sweep owns its folder, just
before the first episode starts (the CLI prints its banner and estimate there)."""


def run_sweep(
    overrides: dict[str, Value],
    grid: Sequence[tuple[str, Sequence[Any]]],
    presets: Iterable[str],
    controllers: Iterable[str],
    *,
    out: Path | None = None,
    workers: int | None = None,
    serial: bool = False,
    dask_address: str | None = None,
    mcap: bool = False,
    quiet: bool = False,
    force: bool = False,
    before_start: BeforeStart | None = None,
) -> SweepResult:
    """Validate everything, run the episodes, write results.csv, results.md and heatmap.png
    to ``out`` (if given; MCAP logs to out/mcap/ with ``mcap``). Raises ConfigError before any
    episode runs when an input is wrong.

    The sweep owns ``out`` while it runs (:func:`owned_folder`): a second sweep into it is
    refused naming this one's pid, and a finished sweep's results and logs there are
    replaced only with ``force``.
    """
    labels = parse_controllers(",".join(controllers))
    names = parse_presets(",".join(presets))
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise ConfigError(f"--workers must be an integer >= 1, got {workers!r}")
    if mcap and out is None:
        raise ConfigError("--mcap needs an output folder (--out)")
    if dask_address is not None:
        check_dask_address(dask_address)
    if out is not None:
        out = check_path("--out", out)
    axes = make_axes(preset(names[0]).with_overrides(overrides), grid)
    n_episodes = math.prod(len(a.values) for a in axes) * len(names) * len(labels)
    if n_episodes > MAX_EPISODES:
        raise ConfigError(
            f"a sweep may have at most {MAX_EPISODES} episodes, got {n_episodes} "
            f"(grid points x presets x controllers)"
        )
    mcap_dir = out / "mcap" if (mcap and out is not None) else None
    episodes = build_episodes(overrides, axes, names, labels, mcap_dir, overwrite=force)
    used = 0 if dask_address is not None else 1 if serial else pool_size(workers, len(episodes))
    with owned_folder(out, episodes, force) if out is not None else contextlib.nullcontext():
        if before_start is not None:
            before_start(episodes, used)
        if dask_address is not None:
            metrics = run_dask(episodes, dask_address, quiet)
        elif serial:
            metrics = run_serial(episodes, quiet)
        else:
            metrics = run_parallel(episodes, workers, quiet)
        table = rows(axes, episodes, metrics)
        files: list[Path] = []
        if out is not None:
            try:
                files += write_results(out, axes, names, labels, table)
            except OSError as exc:  # a full disk: one line, exit 1
                raise StorageError(f"cannot write the sweep's results to {str(out)!r}: "
                                   f"{exc.strerror or exc}") from None
            files += [ep.log_path for ep in episodes if ep.log_path is not None and ep.log_path.exists()]
    return SweepResult(axes, names, labels, table, files, used)


@contextlib.contextmanager
def owned_folder(out: Path, episodes: Sequence[EpisodeSpec], force: bool) -> Iterator[None]:
    """Hold the sweep's lock on ``out`` (:class:`hfpc.log.lock.SweepLock`) for the block;
    before it, refuse a finished sweep's results and any existing episode log (a finished,
    stopped or killed sweep's) unless ``force``, and a link where ``out/mcap`` goes."""
    from hfpc.log.lock import SweepLock
    from hfpc.log.writer import part_path
    from hfpc.safe_files import check_replaceable, kind_at, link_refused

    out.mkdir(parents=True, exist_ok=True)
    with SweepLock(out):
        found = [out / n for n in RESULT_FILES if os.path.lexists(out / n)]
        for f in found:
            check_replaceable("--out", f)
        if found and not force:
            raise ConfigError(f"--out {str(out)!r} holds a finished sweep's results ({found[0].name}); "
                              "pass --force to replace them, or choose another --out")
        logs = [ep.log_path for ep in episodes if ep.log_path is not None]
        if logs:
            mcap_dir = logs[0].parent
            if kind_at(mcap_dir) == "link":
                raise link_refused("the sweep's mcap folder", mcap_dir)
            existing = [p for log in logs for p in (log, part_path(log)) if os.path.lexists(p)]
            for p in existing:
                check_replaceable("--out", p)
            if existing and not force:
                what = "of an unfinished sweep " if existing[0].suffix == ".part" else ""
                raise ConfigError(f"log {existing[0]} {what}already exists; pass --force to replace it, "
                                  "or choose another --out")
            mcap_dir.mkdir(exist_ok=True)
        yield


def write_results(out: Path, axes: Sequence[GridAxis], names: Sequence[str], labels: Sequence[str],
                  table: Sequence[Row]) -> list[Path]:
    """results.csv, results.md and heatmap.png (when the grid has an axis) in ``out``, all or
    none: each is written under a temporary name and renamed over the old one
    (:class:`hfpc.safe_files.Folder`), never through a link."""
    from hfpc.safe_files import Folder

    cols = columns(axes)
    several = len(names) > 1
    panels = [f"{p}/{c}" if several else c for p in names for c in labels] if several else list(labels)
    items: list[tuple[str, Callable[[BinaryIO], object]]] = [
        ("results.csv", lambda f: f.write(csv_text(table, cols).encode())),
        ("results.md", lambda f: f.write(markdown(table, cols).encode())),
    ]
    if axes:
        items.append(("heatmap.png", lambda f: heatmaps(f, axes, panels, table)))
    with Folder(out, what="--out", follow_link=True, create=True) as folder:
        return folder.replace_all(items)
