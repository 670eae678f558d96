"""Episode log: round trip, validity, frames, metadata, refusals, crashes, kills."""

from __future__ import annotations

import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Footer

from helpers import GEOM, require, synthetic_steps
from hfpc.errors import ConfigError, HfpcError
from hfpc.log.channels import TOPICS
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
from hfpc.log.schema import STATE_FIELDS
from hfpc.log.tf import joint_quaternion
from hfpc.log.writer import EpisodeLog, part_path
from hfpc.sim.step import Step
from hfpc.view import LAYOUT

N_STEPS = 400
DT = 1e-3
META = {
    "scenario": {"kappa_N_per_m": "10000.0", "x1e_m": "0.61"},
    "run": {"seed": "7", "command": "pytest"},
}
ATTACH = {"model.xml": b"<mujoco model='arm'>\n  <worldbody/>\n</mujoco>\n"}


def write_episode(path: Path, samples: list[Step], **kw: object) -> Path:
    """The steps in batches of uneven size (as the episode loop hands them over), one event."""
    with EpisodeLog(path, GEOM, metadata=META, attachments=ATTACH, **kw) as log:  # type: ignore[arg-type]
        k = 0
        for size in (1, 7, 100, 1):
            log.write(samples[k : k + size])
            k += size
        log.write(samples[k:])
        log.event(samples[-1].t, "warning", "a warning from the runner")
        return log.close("ok", "reached t_end")


def state_value(st: Step, name: str) -> object:
    """What field ``name`` of /hfpc/state holds for step ``st``: the step's state, and the
    command's reference and diagnostics."""
    c = st.cmd
    pairs = {"q": (st.q1, st.q2), "qd": (st.dq1, st.dq2), "x": (st.x1, st.x2), "x_des": (c.x_s1, c.x_s2),
             "tau": (st.tau1, st.tau2), "r": (c.r1, c.r2), "unknown_torque": (st.u1, st.u2),
             "nn_out": (c.nn_out1, c.nn_out2), "robust": (c.robust1, c.robust2)}  # fmt: skip
    if name in pairs:
        return pairs[name]
    if name in ("beta_hat", "w_norm", "zeta_max", "force_used", "kappa"):
        return getattr(c, name)
    return c.F_s if name == "force_des" else getattr(st, name)


@pytest.fixture(scope="module")
def samples() -> list[Step]:
    return synthetic_steps(N_STEPS)


@pytest.fixture(scope="module")
def episode(tmp_path_factory: pytest.TempPathFactory, samples: list[Step]) -> Path:
    return write_episode(tmp_path_factory.mktemp("log") / "ep.mcap", samples)


def test_round_trip_is_exact(episode: Path, samples: list[Step]) -> None:
    st = read_states(episode)
    assert len(st["t"]) == len(samples)
    for name, kind, _unit, _meaning in STATE_FIELDS:
        if name == "force_error":
            continue
        expected = np.array([state_value(s, name) for s in samples])
        assert np.array_equal(st[name], expected), name  # float64 exact
        assert st[name].shape == ((len(samples), 2) if kind == "2d" else (len(samples),))
    assert np.array_equal(st["force_error"], st["force"] - st["force_des"])
    assert np.array_equal(st["log_time"], [round(s.t * 1e9) for s in samples])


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
            assert field.split("[")[0] in {f.name for f in STATE_FIELDS}, (panel_id, p)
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


def test_tf_reproduces_tip_position(episode: Path, samples: list[Step]) -> None:
    by_time = {round(s.t * 1e9): s for s in samples}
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
        assert abs(pos[0] - s.x1) < 1e-9 and abs(pos[2] - s.x2) < 1e-9 and abs(pos[1]) < 1e-12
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


def test_scene_entities_and_force_arrow(episode: Path, samples: list[Step]) -> None:
    by_time = {round(s.t * 1e9): s for s in samples}
    updates = list(iter_decoded(episode, ["/scene"]))
    assert len(updates) == N_STEPS // 20
    for _ch, message, m in updates:
        ents = {e.id: e for e in m.entities}
        assert set(ents) == {"link1", "link2", "tip", "wall", "reference", "contact_force"}
        assert ents["link1"].frame_id == "link1" and ents["wall"].frame_id == "world"
        s = by_time[message.log_time]
        arrows = ents["contact_force"].arrows
        if s.force > 0:
            (a,) = arrows
            assert a.shaft_length + a.head_length == pytest.approx(FORCE_ARROW_SCALE * s.force)
            assert (a.pose.position.x, a.pose.position.z) == (s.x1, s.x2)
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


def test_metadata_and_attachments_round_trip(episode: Path) -> None:
    meta = read_metadata(episode)
    for name, record in META.items():
        assert meta[name] == record
    assert meta["result"]["status"] == "ok" and meta["result"]["steps"] == str(N_STEPS)
    assert read_attachments(episode) == ATTACH


def test_existing_path_is_refused_and_left_alone(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(ConfigError, match="overwrite=True.*ep.mcap"):
        EpisodeLog(path, GEOM, metadata={}, attachments={})
    assert path.read_bytes() == b"precious"
    assert sorted(tmp_path.iterdir()) == [path]
    write_episode(path, synthetic_steps(30), overwrite=True)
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
    s = synthetic_steps(2)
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
    a, b = synthetic_steps(200, seed=1), synthetic_steps(300, seed=2)

    def run(path: Path, ss: list[Step]) -> None:
        write_episode(path, ss)

    threads = [
        threading.Thread(target=run, args=(tmp_path / "a.mcap", a)),
        threading.Thread(target=run, args=(tmp_path / "b.mcap", b)),
    ]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert np.array_equal(read_states(tmp_path / "a.mcap")["qd"], [(s.dq1, s.dq2) for s in a])
    assert np.array_equal(read_states(tmp_path / "b.mcap")["qd"], [(s.dq1, s.dq2) for s in b])


_FOREVER = """
import sys
from pathlib import Path
from helpers import make_command
from hfpc.log.scene import ArmGeometry
from hfpc.log.writer import EpisodeLog
from hfpc.sim.step import Step
log = EpisodeLog(Path(sys.argv[1]), ArmGeometry(), metadata={"run": {"seed": "1"}},
                 attachments={"model.xml": b"<mujoco/>"})
cmd = make_command(F_s=20.0)
k = 0
print("ready", flush=True)
while True:
    t = k * 1e-3
    log.write([Step(t, t, -t, 0.0, 0.0, 0.0, 0.0, 20.0, 20.0, True, 0.0, 0.0, cmd)])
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
    # what is lost is at most the chunk being filled (CHUNK_SIZE of state, about 700 steps),
    # twice for margin: never the readable prefix before it
    assert n >= written - 1400, (n, written)
    assert np.array_equal(st["t"], np.arange(n) * 1e-3)  # a clean prefix
    assert np.array_equal(st["q"][:, 0], st["t"])
    assert read_metadata(part, recover=True)["run"] == {"seed": "1"}
    assert read_attachments(part, recover=True) == {"model.xml": b"<mujoco/>"}
    with pytest.raises(HfpcError, match="not a complete MCAP file"):
        list(iter_records(part))


def test_bad_step_still_ends_the_log(tmp_path: Path) -> None:
    """A step that cannot be encoded (a torque that is not a float) fails its write; the
    with block still closes the log, with the steps before it and the error as its end."""
    path = tmp_path / "bad.mcap"
    ss = synthetic_steps(10)
    bad = ss[5]._replace(tau1="not a float")
    with pytest.raises(struct.error, match="required argument is not a float"):
        with EpisodeLog(path, GEOM, metadata={}, attachments={}) as log:
            log.write(ss[:5])
            log.write([bad, *ss[6:]])
    assert path.exists() and not part_path(path).exists()
    assert len(read_states(path)["t"]) == 5
    last = read_events(path)[-1]
    assert last.level == "error" and "required argument is not a float" in last.message
    assert read_metadata(path)["result"]["status"] == "error"


def test_event_follows_the_steps_before_it_in_the_file(tmp_path: Path) -> None:
    """An event comes after the steps written before it, so the file (not only the index) is
    in time order, whether steps come one by one or many at once."""
    path = tmp_path / "order.mcap"
    steps = synthetic_steps(20)  # all in contact: no contact events
    with EpisodeLog(path, GEOM, metadata={}, attachments={}) as log:
        for k in range(10):
            log.write(steps[k : k + 1])
        log.event(9 * DT, "warning", "after ten steps")
        log.write(steps[10:20])
        log.event(19 * DT, "info", "after twenty")
        log.close("ok", "done")
    order = []
    topics: dict[int, str] = {}
    for rec in iter_records(path):
        name = type(rec).__name__
        if name == "Channel":
            topics[rec.id] = rec.topic
        elif name == "Message" and topics[rec.channel_id] in ("/hfpc/state", "/events"):
            order.append((topics[rec.channel_id], rec.log_time))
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
        log.write(synthetic_steps(1))
    with pytest.raises(HfpcError, match="wall_moved called after close"):
        log.wall_moved(0.0, 0.01)
