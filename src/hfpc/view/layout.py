"""The Foxglove layout of an n-joint episode: the two-link arm's, shipped as
``layouts/hfpc.json`` (:data:`hfpc.view.LAYOUT`, the one source), and the three-joint one
derived from it (:func:`joint_layout`), shipped beside it as ``layouts/hfpc3.json``.

The derived layout is the source with every joint's panels: the joint-angle and torque
plots get q[2], tau[2]; joint 3 gets its own "unknown torque u, network and bound" plot as
joints 1 and 2 have; and one more plot, below the 3D panel, shows the redundant arm's
H-(dq - dq_s) per joint [rad/s] with the tool angle [rad]. Regenerate the shipped file after
editing the source: ``python -m hfpc.view.layout`` (a test checks that it is in step).
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from typing import Any, Final

from hfpc.errors import ConfigError
from hfpc.sim.record import JOINTS
from hfpc.view import LAYOUT

STATE: Final = "/hfpc/state"
"""The topic the plots read."""
ALL_JOINT_PANELS: Final = ("Plot!hfpcq", "Plot!hfpctau")
"""Plots of the source with one line per joint (joints 1 and 2)."""
PER_JOINT_PANEL: Final = "Plot!hfpcnn{}"
"""The id of the source's plot of one joint (1-based): hfpcnn1, hfpcnn2."""
REDUNDANCY_PANEL: Final = "Plot!hfpcnull"
"""The id of the redundant arm's plot: H-(dq - dq_s) per joint and the tool angle."""
ARM_PANEL: Final = "3D!hfpcarm"
"""The source's 3D panel; the redundancy plot goes below it (the plot columns are full: at
1000 px a sixth plot in the middle column leaves it and the torque plot under 50 px, their
legends folded away, as the browser test saw)."""
REDUNDANCY_SPLIT: Final = 65.0
"""The 3D panel's share [%] of its place in the source, the redundancy plot's the rest."""
_INDEX = re.compile(r"\[(\d+)\]$")


def layout_path(n: int) -> Path:
    """The shipped layout file of an n-joint episode (2: :data:`hfpc.view.LAYOUT`)."""
    _check_joints(n)
    return LAYOUT if n == 2 else LAYOUT.with_name(f"hfpc{n}.json")


def layout_text(n: int) -> str:
    """The layout of an n-joint episode as the shipped file holds it: the source's text for
    two joints, byte for byte; else :func:`joint_layout` as 2-space-indented JSON (the
    source's style)."""
    _check_joints(n)
    if n == 2:
        return LAYOUT.read_text()
    return json.dumps(joint_layout(n), indent=2) + "\n"


def joint_layout(n: int) -> dict[str, Any]:
    """The source layout with the panels of an n-joint arm (module docstring)."""
    _check_joints(n)
    layout: dict[str, Any] = json.loads(LAYOUT.read_text())
    if n == 2:
        return layout
    panels = layout["configById"]
    for pid in ALL_JOINT_PANELS:
        paths = panels[pid]["paths"]
        paths += [_reindexed(paths[-1], j) for j in range(2, n)]
    last = PER_JOINT_PANEL.format(2)
    for j in range(2, n):
        pid = PER_JOINT_PANEL.format(j + 1)
        panels[pid] = _joint_panel(panels[last], j)
        layout["layout"] = _split_after(layout["layout"], PER_JOINT_PANEL.format(j), pid)
    panels[REDUNDANCY_PANEL] = _redundancy_panel(panels[ALL_JOINT_PANELS[0]], n)
    layout["layout"] = _split_after(layout["layout"], ARM_PANEL, REDUNDANCY_PANEL, REDUNDANCY_SPLIT)
    return layout


def _check_joints(n: int) -> None:
    if not isinstance(n, int) or not 2 <= n <= JOINTS:
        raise ConfigError(f"n must be 2 to {JOINTS} joints, got {n!r}")


def _reindexed(path: dict[str, Any], j: int) -> dict[str, Any]:
    """A plot path of joint j (0-based) made from one of another joint: its value's index
    [j] and its label's trailing joint number j + 1 ("q2" -> "q3", "(W^T zeta)2" -> ...)."""
    out = dict(path)
    out["value"] = _INDEX.sub(f"[{j}]", path["value"])
    out["label"] = re.sub(r"\d+$", str(j + 1), path["label"])
    return out


def _joint_panel(source: dict[str, Any], j: int) -> dict[str, Any]:
    """The per-joint plot of joint j (0-based) made from another joint's: its paths
    re-indexed, its titles "Joint <j + 1>: ..."."""
    out = copy.deepcopy(source)
    out["paths"] = [_reindexed(p, j) for p in source["paths"]]
    for key in ("foxglovePanelTitle", "lichtblickPanelTitle"):
        out[key] = re.sub(r"^Joint \d+", f"Joint {j + 1}", source[key])
    return out


def _redundancy_panel(style: dict[str, Any], n: int) -> dict[str, Any]:
    """The plot of H-(dq - dq_s) per joint [rad/s] and the tool angle [rad], drawn like
    ``style`` (a joint plot of the source)."""
    out = copy.deepcopy(style)
    title = "Redundancy: H-(dq - dq_s) per joint [rad/s], tool angle 1^T(q - q_c) [rad]"
    out["foxglovePanelTitle"] = out["lichtblickPanelTitle"] = title
    line = {k: v for k, v in style["paths"][0].items() if k not in ("value", "label")}
    out["paths"] = [
        *({**line, "value": f"{STATE}.null_error[{j}]", "label": f"null{j + 1}"} for j in range(n)),
        {**line, "value": f"{STATE}.tool_angle", "label": "tool angle"},
    ]
    out["yAxisLabel"] = "rad/s, rad"
    return out


def _split_after(node: Any, leaf: str, new: str, percent: float = 50.0) -> Any:
    """The layout tree ``node`` with the panel ``leaf`` split in two along a column, ``new``
    below it; ``leaf`` keeps ``percent`` [%] of the place (half by default)."""
    if node == leaf:
        return {"first": leaf, "second": new, "direction": "column", "splitPercentage": percent}
    if isinstance(node, dict):
        return {**node, "first": _split_after(node["first"], leaf, new, percent),
                "second": _split_after(node["second"], leaf, new, percent)}
    return node


def write_layouts() -> list[Path]:
    """Write the derived layouts (3 to JOINTS joints) beside the source; their paths."""
    out = []
    for n in range(3, JOINTS + 1):
        path = layout_path(n)
        path.write_text(layout_text(n))
        out.append(path)
    return out


if __name__ == "__main__":
    for written in write_layouts():
        print(written)
