"""Episode log: round trip, validity, frames, metadata, refusals, crashes, kills."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as hst
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message

from helpers import GEOM, require, synthetic_rows
from hfpc.errors import ConfigError, HfpcError
from hfpc.log.channels import TOPICS, due
from hfpc.log.reader import (
    iter_decoded,
    iter_records,
    read_attachments,
    read_events,
    read_metadata,
    read_states,
    topic_schemas,
)
from hfpc.log.scene import FORCE_ARROW_SCALE
from hfpc.log.schema import STATE_MESSAGE_SIZE, encode_rows
from hfpc.log.tf import joint_quaternion
from hfpc.log.writer import EpisodeLog, part_path
from hfpc.sim import record
from hfpc.sim.record import FIELDS
from hfpc.view import LAYOUT
from oracle.state import V1_SIZE, encode_state_v1

N_STEPS = 400
DT = 1e-3
META = {
    "scenario": {"kappa_N_per_m": "10000.0", "x1e_m": "0.61"},
    "run": {"seed": "7", "command": "pytest"},
}
ATTACH = {"model.xml": b"<mujoco model='arm'>\n  <worldbody/>\n</mujoco>\n"}


def write_episode(path: Path, samples: np.ndarray, **kw: object) -> Path:
    """The rows in batches of uneven size (as the episode loop hands them over), one event."""
    with EpisodeLog(path, GEOM, metadata=META, attachments=ATTACH, **kw) as log:  # type: ignore[arg-type]
        k = 0
        for size in (1, 7, 100, 1):
            log.write(samples[k : k + size])
            k += size
        log.write(samples[k:])
        log.event(float(samples["t"][-1]), "warning", "a warning from the runner")
        return log.close("ok", "reached t_end")


@pytest.fixture(scope="module")
def samples() -> np.ndarray:
    return synthetic_rows(N_STEPS)


@pytest.fixture(scope="module")
def episode(tmp_path_factory: pytest.TempPathFactory, samples: np.ndarray) -> Path:
    return write_episode(tmp_path_factory.mktemp("log") / "ep.mcap", samples)


def _bits(a: np.ndarray) -> np.ndarray:
    """The float64 values' bit patterns (tells -0.0 from 0.0 and NaN payloads apart)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def unusual_rows(n: int, seed: int = 0) -> np.ndarray:
    """n rows of random values, a third of them NaN, +-inf, -0.0, 0.0, the smallest subnormal
    or the largest float; t = k ms; the bools 0 or 1."""
    rng = np.random.default_rng(seed)
    values = rng.standard_normal((n, record.WIDTH)) * 10.0 ** rng.integers(-300, 300, (n, record.WIDTH))
    odd = np.array([np.nan, np.inf, -np.inf, -0.0, 0.0, 5e-324, 1.7976931348623157e308])
    pick = rng.random(values.shape) < 1 / 3
    values[pick] = rng.choice(odd, pick.sum())
    rows = record.rows(values)
    rows["t"] = np.arange(n) * 1e-3
    for f in FIELDS:
        if f.wire == "?":
            rows[f.name] = rng.random(n) < 0.5
    return rows


def logged(rows: np.ndarray, name: str) -> np.ndarray:
    """What a log of the two-link arm (GEOM) holds of field ``name`` of ``rows``: a joint
    field's first two values."""
    return rows[name][:, :2] if FIELDS[record.NAMES.index(name)].per_joint else rows[name]


def test_round_trip_is_exact(episode: Path, samples: np.ndarray) -> None:
    st = read_states(episode)
    for f in FIELDS:
        want = samples[f.name] != 0 if f.wire == "?" else logged(samples, f.name)
        assert np.array_equal(st[f.name], want), f.name  # float64 exact
        assert st[f.name].shape == ((N_STEPS, 2) if f.repeated else (N_STEPS,))
    assert np.array_equal(st["log_time"], np.rint(samples["t"] * 1e9))


def test_unusual_values_round_trip_bit_for_bit(tmp_path: Path) -> None:
    rows = unusual_rows(3000)
    st = read_states(write_episode(tmp_path / "odd.mcap", rows))
    for f in FIELDS:
        if f.wire == "?":
            assert np.array_equal(st[f.name], rows[f.name] == 1.0), f.name
        else:
            assert np.array_equal(_bits(st[f.name]), _bits(logged(rows, f.name))), f.name


def test_messages_are_what_the_20_field_encoder_made_then_fields_21_on() -> None:
    """Fields 1-20 byte for byte as the struct encoder of the 20-field logs wrote them (a
    bool true where the value is not 0, NaN too); the new fields after them."""
    rows = unusual_rows(500, seed=1)
    rows["contact"][::7] = np.nan
    data = encode_rows(rows)
    assert len(data) == 500 * STATE_MESSAGE_SIZE
    for i, row in enumerate(rows):
        assert data[i * STATE_MESSAGE_SIZE : i * STATE_MESSAGE_SIZE + V1_SIZE] == encode_state_v1(row), i


def test_a_generic_protobuf_decoder_reads_every_field(tmp_path: Path) -> None:
    """mcap-protobuf-support's decoder, with the schema the file carries (Foxglove's way)."""
    rows = unusual_rows(200, seed=2)
    decoded = [m for _ch, _msg, m in iter_decoded(write_episode(tmp_path / "g.mcap", rows), ["/hfpc/state"])]
    assert len(decoded) == len(rows)
    for f in FIELDS:
        values = np.array([list(getattr(m, f.name)) if f.repeated else getattr(m, f.name) for m in decoded])
        if f.wire == "?":
            assert np.array_equal(values, rows[f.name] == 1.0), f.name
        else:
            assert np.array_equal(_bits(values), _bits(logged(rows, f.name))), f.name


def test_file_validates_with_crcs(episode: Path) -> None:
    records = list(iter_records(episode))  # StreamReader, chunk + data-section CRCs
    assert isinstance(records[-1], Footer)
    with open(episode, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert sum(1 for _ in reader.iter_messages()) > N_STEPS


def test_pymcap_cli_doctor(episode: Path) -> None:
    exe = shutil.which("pymcap-cli") or str(Path(sys.executable).parent / "pymcap-cli")
    require(None if Path(exe).exists() else "pymcap-cli is not installed beside this Python (extra 'test')")
    res = subprocess.run([exe, "doctor", str(episode)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "passed" in res.stdout


def test_topics_and_schemas(episode: Path) -> None:
    assert topic_schemas(episode) == {
        "/hfpc/state": "hfpc.State",
        "/tf": "foxglove.FrameTransforms",
        "/scene": "foxglove.SceneUpdate",
        "/events": "foxglove.Log",
    }
    assert set(TOPICS) == set(topic_schemas(episode))


def _layout_topics(layout: dict[str, Any]) -> set[str]:
    topics = set()
    for panel_id, cfg in layout["configById"].items():
        for p in cfg.get("paths", []):
            topic, _, field = p["value"].partition(".")
            topics.add(topic)
            assert field.split("[")[0] in {f.name for f in FIELDS}, (panel_id, p)
        topics.update(cfg.get("topics", {}))
        if "topicToRender" in cfg:
            topics.add(cfg["topicToRender"])
    return topics


def _layout_ids(node: object) -> set[str]:
    if isinstance(node, str):
        return {node}
    assert isinstance(node, dict) and node["direction"] in ("row", "column")
    return _layout_ids(node["first"]) | _layout_ids(node["second"])


def test_layout_shape_and_topics_exist(episode: Path) -> None:
    layout = json.loads(LAYOUT.read_text())
    assert {"configById", "globalVariables", "userNodes", "layout"} <= set(layout)
    assert _layout_ids(layout["layout"]) == set(layout["configById"])
    kinds = {pid.split("!")[0] for pid in layout["configById"]}
    assert kinds == {"Plot", "3D", "RosOut", "Image"}
    assert layout["configById"]["3D!hfpcarm"]["followTf"] == "world"
    # the Image panel shows the side camera, a channel only an episode with video has
    images = [cfg for pid, cfg in layout["configById"].items() if pid.startswith("Image!")]
    assert [cfg["imageMode"]["imageTopic"] for cfg in images] == ["/camera/side"]
    topics = _layout_topics(layout)
    assert {"/hfpc/state", "/scene", "/events"} <= topics
    assert topics <= set(topic_schemas(episode))


def _rotate(q: tuple[float, float, float, float], v: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def test_joint_quaternion_lifts_the_arm() -> None:
    for angle in (0.0, 0.3, 1.2, -2.0):
        v = _rotate(joint_quaternion(angle), np.array([1.0, 0.0, 0.0]))
        assert np.allclose(v, [np.cos(angle), 0.0, np.sin(angle)], atol=1e-15)


def test_tf_reproduces_tip_position(episode: Path, samples: np.ndarray) -> None:
    by_time = {round(s["t"] * 1e9): s for s in samples}
    n = 0
    for _ch, message, m in iter_decoded(episode, ["/tf"]):
        chain = [(tf.parent_frame_id, tf.child_frame_id) for tf in m.transforms]
        assert chain == [("world", "link1"), ("link1", "link2"), ("link2", "tip")]
        pos, rot = np.zeros(3), (0.0, 0.0, 0.0, 1.0)
        for tf in m.transforms:
            assert tf.timestamp.seconds * 10**9 + tf.timestamp.nanos == message.log_time
            tr = np.array([tf.translation.x, tf.translation.y, tf.translation.z])
            pos = pos + _rotate(rot, tr)
            r = tf.rotation
            rot = _qmul(rot, (r.x, r.y, r.z, r.w))
        s = by_time[message.log_time]
        x1, x2 = s["x"]
        assert abs(pos[0] - x1) < 1e-9 and abs(pos[2] - x2) < 1e-9 and abs(pos[1]) < 1e-12
        n += 1
    assert n == N_STEPS // 20  # 50 Hz over 0.4 s


def _qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def test_scene_entities_and_force_arrow(episode: Path, samples: np.ndarray) -> None:
    by_time = {round(s["t"] * 1e9): s for s in samples}
    updates = list(iter_decoded(episode, ["/scene"]))
    assert len(updates) == N_STEPS // 20
    for _ch, message, m in updates:
        ents = {e.id: e for e in m.entities}
        assert set(ents) == {"link1", "link2", "tip", "wall", "reference", "contact_force"}
        assert ents["link1"].frame_id == "link1" and ents["wall"].frame_id == "world"
        s = by_time[message.log_time]
        arrows = ents["contact_force"].arrows
        if s["force"] > 0:
            (a,) = arrows
            assert a.shaft_length + a.head_length == pytest.approx(FORCE_ARROW_SCALE * s["force"])
            assert (a.pose.position.x, a.pose.position.z) == tuple(s["x"])
            ref = ents["reference"].spheres[0].pose.position
            assert (ref.x, ref.z) == tuple(s["x_des"])
        else:
            assert len(arrows) == 0


def test_events_contact_warning_and_end(episode: Path) -> None:
    ev = read_events(episode)
    contact = [(e.t, e.message.split(" at")[0]) for e in ev if e.message.startswith("contact")]
    assert contact == [
        (0.0, "contact made"), (0.1, "contact lost"), (0.15, "contact made"),
        (0.3, "contact lost"), (0.32, "contact made"),
    ]  # fmt: skip
    assert any(e.level == "warning" and "from the runner" in e.message for e in ev)
    assert (ev[-1].level, ev[-1].message) == ("info", "episode end: status=ok: reached t_end")


def _file_order(path: Path) -> list[tuple[str, int]]:
    """(topic, log_time) of every message, in the order of the file."""
    topics: dict[int, str] = {}
    order = []
    for rec in iter_records(path):
        if isinstance(rec, Channel):
            topics[rec.id] = rec.topic
        elif isinstance(rec, Message):
            order.append((topics[rec.channel_id], rec.log_time))
    return order


def _per_step_order(rows: np.ndarray, period_ns: int = 20_000_000) -> list[tuple[str, int]]:
    """(topic, log_time) of the messages the writer of one step at a time wrote for ``rows``:
    each state, then a contact change, then /tf and /scene when due (both at 50 Hz)."""
    out, contact, next_ns = [], False, 0
    for r in rows:
        t_ns = round(r["t"] * 1e9)
        out.append(("/hfpc/state", t_ns))
        if (r["contact"] != 0) != contact:
            contact = not contact
            out.append(("/events", t_ns))
        if t_ns >= next_ns:
            next_ns = (t_ns // period_ns + 1) * period_ns
            out += [("/tf", t_ns), ("/scene", t_ns)]
    return out


@pytest.mark.parametrize("cuts", [(), (100, 150, 300, 320), (99, 101, 149, 151, 399), tuple(range(1, 400))])
def test_messages_and_their_order_do_not_depend_on_the_batches(
    tmp_path: Path, samples: np.ndarray, cuts: tuple[int, ...]
) -> None:
    """Contact events (a batch's first row against the batch before), /tf and /scene at the
    rows where they are due, each message after its row's state in the file."""
    path = tmp_path / "b.mcap"
    with EpisodeLog(path, GEOM, metadata={}, attachments={}) as log:
        for batch in np.split(samples, list(cuts)):
            log.write(batch)
        log.close("ok", "")
    assert _file_order(path)[:-1] == _per_step_order(samples)  # the last: the episode's end
    changes = [0, 100, 150, 300, 320]
    assert [e.message for e in read_events(path)][:-1] == [
        f"contact {'made' if samples['contact'][k] else 'lost'} at t={samples['t'][k]:.4f} s, "
        f"F={samples['force'][k]:.4g} N" for k in changes]  # fmt: skip


@given(times=hst.lists(hst.integers(0, 10**6), max_size=60), period=hst.integers(1, 5000),
       cuts=hst.lists(hst.integers(0, 60), max_size=5))  # fmt: skip
def test_due_is_the_per_step_grid(times: list[int], period: int, cuts: list[int]) -> None:
    """Times in any order, repeated or not, in any batches: the rows the per-step rule picks
    (due when t >= the next grid time, which then becomes the grid time after t)."""
    want, next_ns = [], 0
    for i, t in enumerate(times):
        if t >= next_ns:
            want.append(i)
            next_ns = (t // period + 1) * period
    got, cell, start = [], 0, 0
    for part in np.split(np.array(times, dtype=np.int64), sorted(cuts)):
        if len(part):
            at, cell = due(part, period, cell)
            got += (at + start).tolist()
        start += len(part)
    assert got == want and cell * period == next_ns


def test_metadata_and_attachments_round_trip(episode: Path) -> None:
    meta = read_metadata(episode)
    for name, entry in META.items():
        assert meta[name] == entry
    assert meta["result"]["status"] == "ok" and meta["result"]["steps"] == str(N_STEPS)
    assert read_attachments(episode) == ATTACH


def test_existing_path_is_refused_and_left_alone(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(ConfigError, match="overwrite=True.*ep.mcap"):
        EpisodeLog(path, GEOM, metadata={}, attachments={})
    assert path.read_bytes() == b"precious"
    assert sorted(tmp_path.iterdir()) == [path]
    write_episode(path, synthetic_rows(30), overwrite=True)
    assert len(read_states(path)["t"]) == 30


def test_exception_in_with_block_leaves_closed_log(tmp_path: Path) -> None:
    path = tmp_path / "crash.mcap"
    with pytest.raises(RuntimeError, match="boom"):
        with EpisodeLog(path, GEOM, metadata=META, attachments={}):
            raise RuntimeError("boom: simulation diverged\nsecond line")
    assert path.exists() and not part_path(path).exists()
    assert isinstance(list(iter_records(path))[-1], Footer)
    last = read_events(path)[-1]
    assert last.level == "error"
    assert last.message == "episode end: status=error: RuntimeError: boom: simulation diverged"
    assert read_metadata(path)["result"]["status"] == "error"


def test_bad_arguments_name_the_parameter(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="tf_rate_hz must be a finite number > 0"):
        EpisodeLog(tmp_path / "a.mcap", GEOM, metadata={}, attachments={}, tf_rate_hz=0.0)
    with pytest.raises(ConfigError, match="metadata names"):
        EpisodeLog(tmp_path / "a.mcap", GEOM, metadata={"result": {}}, attachments={})
    assert list(tmp_path.iterdir()) == []
    s = synthetic_rows(2)
    with EpisodeLog(tmp_path / "b.mcap", GEOM, metadata={}, attachments={}) as log:
        with pytest.raises(ConfigError, match="level must be one of 'info', 'warning', 'error'"):
            log.event(0.0, "debug", "x")
        log.write(s[:1])
        log.close("ok", "done")
    with pytest.raises(HfpcError, match="after close"):
        log.write(s[1:])
    with pytest.raises(HfpcError, match="after close"):
        log.event(0.0, "info", "x")
    assert len(read_states(tmp_path / "b.mcap")["t"]) == 1


def test_parallel_episodes_do_not_mix(tmp_path: Path) -> None:
    a, b = synthetic_rows(200, seed=1), synthetic_rows(300, seed=2)

    def run(path: Path, ss: np.ndarray) -> None:
        write_episode(path, ss)

    threads = [
        threading.Thread(target=run, args=(tmp_path / "a.mcap", a)),
        threading.Thread(target=run, args=(tmp_path / "b.mcap", b)),
    ]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert np.array_equal(read_states(tmp_path / "a.mcap")["qd"], logged(a, "qd"))
    assert np.array_equal(read_states(tmp_path / "b.mcap")["qd"], logged(b, "qd"))


_FOREVER = """
import sys
from pathlib import Path
from hfpc.log.scene import ArmGeometry
from hfpc.log.writer import EpisodeLog
from hfpc.sim.record import empty, rows
log = EpisodeLog(Path(sys.argv[1]), ArmGeometry(), metadata={"run": {"seed": "1"}},
                 attachments={"model.xml": b"<mujoco/>"})
row = rows(empty(1))
row["force"], row["contact"] = 20.0, 1.0
k = 0
print("ready", flush=True)
while True:
    t = k * 1e-3
    row["t"] = t
    row["q"][0, :2] = t, -t
    log.write(row)
    k += 1
    if k % 500 == 0:
        print(k, flush=True)
"""


def test_sigkill_leaves_readable_prefix(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    here = Path(__file__).resolve().parent
    env = {**os.environ, "PYTHONPATH": f"{here.parent / 'src'}{os.pathsep}{here}"}
    proc = subprocess.Popen(
        [sys.executable, "-c", _FOREVER, str(path)], stdout=subprocess.PIPE, text=True, env=env
    )
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "ready"
    written = 0
    while written < 5000:  # steps handed to the log, as the writer reports them: an event, not a time
        written = int(proc.stdout.readline())
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    proc.stdout.close()
    part = part_path(path)
    assert proc.returncode == -signal.SIGKILL and part.exists() and not path.exists()
    st = read_states(part, recover=True)
    n = len(st["t"])
    # what is lost is at most the chunk being filled (CHUNK_SIZE, about 320 steps),
    # twice for margin: never the readable prefix before it
    assert n >= written - 1400, (n, written)
    assert np.array_equal(st["t"], np.arange(n) * 1e-3)  # a clean prefix
    assert np.array_equal(st["q"][:, 0], st["t"])
    assert read_metadata(part, recover=True)["run"] == {"seed": "1"}
    assert read_attachments(part, recover=True) == {"model.xml": b"<mujoco/>"}
    with pytest.raises(HfpcError, match="not a complete MCAP file"):
        list(iter_records(part))


def test_a_refused_batch_still_ends_the_log(tmp_path: Path) -> None:
    """A batch with a time that is no log time (NaN), or not of ROW rows, is refused whole
    before any of it is written; the with block still closes the log, with the rows before
    it and the error as its end."""
    path = tmp_path / "bad.mcap"
    rows = synthetic_rows(10)
    bad = rows[5:].copy()
    bad["t"][3] = np.nan
    not_rows = "^rows must be an array of the record's ROW dtype, got "
    with pytest.raises(HfpcError, match=r"^the rows' times t must be finite and >= 0 \[s\], got nan$"):
        with EpisodeLog(path, GEOM, metadata={}, attachments={}) as log:
            log.write(rows[:5])
            with pytest.raises(HfpcError, match=not_rows + "float64$"):
                log.write(np.zeros(3))
            with pytest.raises(HfpcError, match=not_rows + "<class 'list'>$"):
                log.write([])
            log.write(bad)
    assert path.exists() and not part_path(path).exists()
    assert len(read_states(path)["t"]) == 5
    last = read_events(path)[-1]
    assert last.level == "error" and "times t must be finite" in last.message
    assert read_metadata(path)["result"]["status"] == "error"
    assert read_metadata(path)["result"]["steps"] == "5"


def test_event_follows_the_steps_before_it_in_the_file(tmp_path: Path) -> None:
    """An event comes after the steps written before it, so the file (not only the index) is
    in time order, whether steps come one by one or many at once."""
    path = tmp_path / "order.mcap"
    steps = synthetic_rows(20)  # all in contact: no contact events
    with EpisodeLog(path, GEOM, metadata={}, attachments={}) as log:
        for k in range(10):
            log.write(steps[k : k + 1])
        log.event(9 * DT, "warning", "after ten steps")
        log.write(steps[10:20])
        log.event(19 * DT, "info", "after twenty")
        log.close("ok", "done")
    order = [(topic, t) for topic, t in _file_order(path) if topic in ("/hfpc/state", "/events")]
    states = [t for topic, t in order if topic == "/hfpc/state"]
    assert states == [round(k * DT * 1e9) for k in range(20)]
    i_first = order.index(("/events", round(9 * DT * 1e9)))
    assert [t for topic, t in order[:i_first] if topic == "/hfpc/state"] == states[:10]
    i_second = order.index(("/events", round(19 * DT * 1e9)))
    assert [t for topic, t in order[:i_second] if topic == "/hfpc/state"] == states
    assert read_metadata(path)["result"]["steps"] == "20"


def test_write_after_close_is_refused(tmp_path: Path) -> None:
    log = EpisodeLog(tmp_path / "closed.mcap", GEOM, metadata={}, attachments={})
    log.close("ok", "done")
    with pytest.raises(HfpcError, match="write called after close"):
        log.write(synthetic_rows(1))
    with pytest.raises(HfpcError, match="wall_moved called after close"):
        log.wall_moved(0.0, 0.01)
