"""The log and the views of an n-joint arm: a three-link episode (the ``redundant`` preset, on
both plants) logs three values per joint field, a /tf chain of four frames and a /scene of
three links, reads back as its own series and draws the redundancy figure; its Foxglove
layout has every joint. The two-link arm's /tf and /hfpc/state bytes are checked against
encodings made independently here (the SDK's own /tf message, the 20-field struct encoder
and a generic protobuf encoder of the state)."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from helpers import GEOM, message_class, synthetic_rows
from hfpc.errors import ConfigError
from hfpc.log.reader import iter_decoded, iter_messages, read_states
from hfpc.log.scene import ArmGeometry, SceneEncoder, entity_ids
from hfpc.log.schema import (
    SCHEMA_NAME,
    STATE_MESSAGE_SIZE,
    message_joints,
    message_size,
    state_file_descriptor_set,
)
from hfpc.log.tf import TransformsEncoder
from hfpc.log.writer import EpisodeLog
from hfpc.presets import preset
from hfpc.sim import record
from hfpc.sim.episode import EpisodeResult, run_episode
from hfpc.sim.record import FIELDS
from hfpc.view import LAYOUT
from hfpc.view.layout import REDUNDANCY_PANEL, joint_layout, layout_path, layout_text
from hfpc.view.plots import FIGURES, REDUNDANCY_FIGURES, draw_figures, plot_paper_figures
from oracle.state import V1_SIZE, encode_state_v1
from sdk_oracles import arm_transforms

PLANTS = ("ideal", "mujoco")
DURATION = 0.5
"""[s] of the redundant episodes: 25 /tf and /scene messages at 50 Hz."""


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[EpisodeResult, Path]]:
    """The redundant preset's first DURATION s on each plant, logged, its rows kept."""
    out = {}
    for plant in PLANTS:
        s = preset("redundant").with_overrides({"duration": DURATION, "plant": plant})
        path = tmp_path_factory.mktemp(plant) / "redundant.mcap"
        result = run_episode(s, log_path=path)
        assert result.ok and result.log_path == path, result.metrics.reason
        out[plant] = (result, path)
    return out


def _lengths() -> tuple[float, ...]:
    """The link lengths of the redundant preset's plant (both plants' arm) [m]."""
    from hfpc.model.plant import build_plant

    lengths = build_plant(preset("redundant")).lengths
    assert len(lengths) == 3
    return lengths


@pytest.mark.parametrize("plant", PLANTS)
def test_a_three_joint_log_reads_back_as_its_series(runs: dict[str, tuple[EpisodeResult, Path]],
                                                    plant: str) -> None:
    result, path = runs[plant]
    states = read_states(path)
    n = len(states["t"])
    assert n == len(result.series["t"]) == round(DURATION / preset("redundant").dt)
    for f in FIELDS:
        got, want = states[f.name], result.series[f.name]
        if f.wire == "?":
            assert np.array_equal(got, want != 0), f.name
        else:
            assert got.shape == ((n, 3) if f.per_joint else (n, 2) if f.repeated else (n,)), f.name
            assert np.array_equal(got, want, equal_nan=True), f.name  # float64 exact
    assert np.abs(states["null_error"]).max() > 0.0  # a redundant arm: H- is not zero
    data = [m.data for _s, _c, m in iter_messages(path, ["/hfpc/state"])]
    assert {len(d) for d in data} == {message_size(3)} and message_joints(data[0]) == 3


def _rotate(q: tuple[float, float, float, float], v: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


@pytest.mark.parametrize("plant", PLANTS)
def test_tf_is_the_four_frame_chain_of_the_three_links(runs: dict[str, tuple[EpisodeResult, Path]],
                                                       plant: str) -> None:
    """world -> link1 -> link2 -> link3 -> tip, the plant's link lengths, each joint's angle;
    composed, the chain puts the tip where the row's x is."""
    result, path = runs[plant]
    lengths = _lengths()
    s = result.series
    by_time = {round(t * 1e9): k for k, t in enumerate(s["t"])}
    count = 0
    for _ch, message, m in iter_decoded(path, ["/tf"]):
        chain = [(tf.parent_frame_id, tf.child_frame_id) for tf in m.transforms]
        assert chain == [("world", "link1"), ("link1", "link2"), ("link2", "link3"), ("link3", "tip")]
        assert [tf.translation.x for tf in m.transforms] == [0.0, *lengths]
        k = by_time[message.log_time]
        pos, rot = np.zeros(3), (0.0, 0.0, 0.0, 1.0)
        for tf in m.transforms:
            pos = pos + _rotate(rot, np.array([tf.translation.x, tf.translation.y, tf.translation.z]))
            r = tf.rotation
            rot = _qmul(rot, (r.x, r.y, r.z, r.w))
        assert np.allclose([pos[0], pos[2]], s["x"][k], atol=1e-9), (pos, s["x"][k])
        count += 1
    assert count == round(DURATION * 50)


@pytest.mark.parametrize("plant", PLANTS)
def test_scene_draws_three_links(runs: dict[str, tuple[EpisodeResult, Path]], plant: str) -> None:
    _result, path = runs[plant]
    lengths = _lengths()
    for _ch, _msg, m in iter_decoded(path, ["/scene"]):
        assert [e.id for e in m.entities] == list(entity_ids(3))
        links = m.entities[:3]
        assert [e.frame_id for e in links] == ["link1", "link2", "link3"]
        assert [e.cylinders[0].size.z for e in links] == list(lengths)


def test_geometry_and_encoders_refuse_a_wrong_joint_count() -> None:
    for bad in ((0.4,), (0.1, 0.2, 0.3, 0.4), 0.4):
        with pytest.raises(ConfigError, match=r"^lengths must be 2 to 3 link lengths \[m\], got "):
            ArmGeometry(lengths=bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^lengths\[2\] must be a finite number > 0"):
        ArmGeometry(lengths=(0.4, 0.4, -0.1))
    with pytest.raises(ConfigError, match=r"^q must hold 3 joint angles \[rad\], got 2$"):
        TransformsEncoder((0.4, 0.4, 0.2)).encode(0, (0.1, 0.2))


# --- the two-link arm: the same bytes as before ------------------------------------------


@pytest.fixture(scope="module")
def two_link_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    rows = synthetic_rows(300, seed=4)
    rows["singular"] = 1.0  # no field is 0 (a generic proto3 encoder leaves a zero out)
    path = tmp_path_factory.mktemp("two") / "ep.mcap"
    with EpisodeLog(path, GEOM, metadata={}, attachments={}) as log:
        log.write(rows)
        log.close("completed", "test")
    return path, rows


def test_two_link_tf_bytes_are_the_sdks(two_link_log: tuple[Path, np.ndarray]) -> None:
    """Every /tf message of a two-link log is, byte for byte, the SDK's own encoding of the
    three transforms world -> link1 -> link2 -> tip at the row's two angles."""
    path, rows = two_link_log
    by_time = {round(t * 1e9): r for t, r in zip(rows["t"], rows, strict=True)}
    messages = [m for _s, _c, m in iter_messages(path, ["/tf"])]
    assert len(messages) == 300 // 20
    for m in messages:
        q = by_time[m.log_time]["q"]
        assert q[2] == 0.0  # a two-link row
        assert m.data == arm_transforms(m.log_time, q[:2].tolist(), GEOM.lengths).encode()


def test_two_link_tf_bytes_are_those_of_the_two_angle_encoder() -> None:
    """Fixed messages of the encoder of (q1, q2) the three-link one replaced (its output, kept)."""
    enc = TransformsEncoder((0.432, 0.432))
    assert enc.encode(1_250_000_000, (0.3, -1.2)).hex() == (
        "0a2d0a0708011080e59a771205776f726c641a056c696e6b3122002a121122eddfe9c920c3bf2137e95e3e03a4ef3f0a36"
        "0a0708011080e59a7712056c696e6b311a056c696e6b32220909d9cef753e3a5db3f2a12115941a5178d11e23f21155b48"
        "3c2669ea3f0a2b0a0708011080e59a7712056c696e6b321a03746970220909d9cef753e3a5db3f2a0921000000000000f03f"
    )
    assert enc.encode(0, (0.0, 0.7)).hex() == (
        "0a1d0a001205776f726c641a056c696e6b3122002a0921000000000000f03f0a2f0a0012056c696e6b311a056c696e6b32"
        "220909d9cef753e3a5db3f2a12118b0a39a509f2d5bf21b7e50d5d570fee3f0a240a0012056c696e6b321a03746970220909"
        "d9cef753e3a5db3f2a0921000000000000f03f"
    )


STATE = message_class(SimpleNamespace(name=SCHEMA_NAME, data=state_file_descriptor_set()))
"""hfpc.State as a generic protobuf encoder builds it from the log's schema (proto3)."""


def _later_fields(row: np.void) -> bytes:
    """Fields 21 on of a two-link row by the generic encoder (field-number order, packed)."""
    m = STATE()
    for f in FIELDS[20:]:
        if f.repeated:
            getattr(m, f.name).extend(row[f.name][: f.width(2)].tolist())
        else:
            setattr(m, f.name, bool(row[f.name]) if f.wire == "?" else float(row[f.name]))
    return bytes(m.SerializeToString())


def test_two_link_state_bytes(two_link_log: tuple[Path, np.ndarray]) -> None:
    """A two-link state message is STATE_MESSAGE_SIZE bytes: fields 1-20 as the 20-field
    struct encoder wrote them, then fields 21 on as a generic protobuf encoder writes them."""
    path, rows = two_link_log
    messages = [m for _s, _c, m in iter_messages(path, ["/hfpc/state"])]
    assert len(messages) == len(rows) and STATE_MESSAGE_SIZE == message_size(2)
    for m, row in zip(messages, rows, strict=True):
        assert len(m.data) == STATE_MESSAGE_SIZE and message_joints(m.data) == 2
        assert m.data[:V1_SIZE] == encode_state_v1(row)
        assert m.data[V1_SIZE:] == _later_fields(row)


def test_two_link_scene_is_the_two_links() -> None:
    args = (10**9, (0.61, 0.0), (0.61, 0.0), 20.0)
    assert SceneEncoder(GEOM).encode(*args) == SceneEncoder(ArmGeometry(lengths=(0.432, 0.432))).encode(*args)
    assert entity_ids(2) == ("link1", "link2", "tip", "wall", "reference", "contact_force")


# --- the views -----------------------------------------------------------------------------


def _lines(fig: Any) -> list[np.ndarray]:
    return [np.asarray(line.get_xydata()) for ax in fig.axes for line in ax.get_lines()
            if len(line.get_xydata()) > 2]  # fmt: skip


def test_a_three_joint_series_draws_every_joint_and_the_redundancy_figure() -> None:
    s = record.series(synthetic_rows(400, seed=6, joints=3), 3)
    s["null_error"] = np.abs(s["null_error"]) + 1e-6  # positive: a log axis
    drawn = dict(draw_figures(s))
    names = [name for name, _t, _d in FIGURES + REDUNDANCY_FIGURES]
    assert list(drawn) == names and names[-1] == "fig_redundancy.png"
    for name, field in (("fig4_joint_trajectory.png", "q"), ("fig5_joint_velocity.png", "qd")):
        got = _lines(drawn[name])
        assert len(got) == 3
        for j, xy in enumerate(got):
            np.testing.assert_array_equal(xy[:, 1], s[field][:, j])
    assert len(drawn["fig6_network.png"].axes) == 4  # a row per joint, then |W^|
    red = drawn["fig_redundancy.png"]
    got = _lines(red)
    np.testing.assert_array_equal(got[0][:, 1], np.linalg.norm(s["null_error"], axis=1))
    np.testing.assert_array_equal(got[1][:, 1], s["centring"])
    np.testing.assert_array_equal(got[2][:, 1], s["tool_angle"])
    assert red.axes[0].get_yscale() == "log"


def test_a_two_joint_series_draws_the_paper_figures_only() -> None:
    s = record.series(synthetic_rows(100), 2)
    assert list(dict(draw_figures(s))) == [name for name, _t, _d in FIGURES]


@pytest.mark.parametrize("plant", PLANTS)
def test_hfpc_plot_of_a_three_joint_log(runs: dict[str, tuple[EpisodeResult, Path]], plant: str,
                                         tmp_path: Path) -> None:
    _result, path = runs[plant]
    paths = plot_paper_figures(path, tmp_path / "figs")
    assert [p.name for p in paths] == [name for name, _t, _d in FIGURES + REDUNDANCY_FIGURES]
    assert all(p.stat().st_size > 1000 for p in paths)


def _paths(layout: dict[str, Any]) -> set[str]:
    return {p["value"] for cfg in layout["configById"].values() for p in cfg.get("paths", [])}


def _ids(node: Any) -> set[str]:
    return {node} if isinstance(node, str) else _ids(node["first"]) | _ids(node["second"])


def test_the_three_joint_layout_shows_every_joint() -> None:
    layout = joint_layout(3)
    paths = _paths(layout)
    for field in ("q", "tau", "unknown_torque", "nn_out", "robust", "null_error"):
        assert {f"/hfpc/state.{field}[{j}]" for j in range(3)} <= paths, field
    assert "/hfpc/state.tool_angle" in paths
    assert _ids(layout["layout"]) == set(layout["configById"])
    names = {f.name for f in FIELDS}
    assert {p.removeprefix("/hfpc/state.").split("[")[0] for p in paths} <= names
    red = layout["configById"][REDUNDANCY_PANEL]["paths"]
    assert [p["value"] for p in red][-1] == "/hfpc/state.tool_angle"


def test_the_two_joint_layout_is_the_shipped_file_and_the_three_joint_one_is_in_step() -> None:
    assert layout_path(2) == LAYOUT and layout_text(2) == LAYOUT.read_text()
    assert "/hfpc/state.q[2]" not in _paths(json.loads(layout_text(2)))
    assert layout_path(3).read_text() == layout_text(3), "run python -m hfpc.view.layout"
    with pytest.raises(ConfigError, match="^n must be 2 to 3 joints, got 4$"):
        layout_path(4)
