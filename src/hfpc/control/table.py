"""The controllers by name: one row each.

A row names the controller, the compiled command it runs (``kind``, dispatched in
:func:`hfpc.control.kernel.command`), whether its torque has the RBF network's W^T zeta
and the adaptive bound, and the factory (``module:function``) that builds its arrays from
a scenario and the nominal arm. A new controller is its module and one row here. The
module imports nothing heavy: the scenario validates names against it.
"""

from __future__ import annotations

from typing import Final, NamedTuple

LAW: Final = 0
"""Kind: the paper's law (19)-(32), its switches in the gains."""
RAIBERT_CRAIG: Final = 1
"""Kind: the classical hybrid force/position baseline."""


class ControllerSpec(NamedTuple):
    """name; kind (LAW or RAIBERT_CRAIG); network: W^T zeta in the torque; bound: the
    adaptive robust term in the torque; factory: ``module:function`` of the blocks; summary."""

    name: str
    kind: int
    network: bool
    bound: bool
    factory: str
    summary: str


TABLE: Final = (
    ControllerSpec("paper", LAW, True, True, "hfpc.control.law:law_blocks",
                   "the paper's law: model term, RBF network and adaptive bound"),
    ControllerSpec("model", LAW, False, False, "hfpc.control.law:law_blocks",
                   "the model term h^ and tau_e alone"),
    ControllerSpec("model+nn", LAW, True, False, "hfpc.control.law:law_blocks",
                   "the model term and the network"),
    ControllerSpec("model+bound", LAW, False, True, "hfpc.control.law:law_blocks",
                   "the model term and the adaptive bound"),
    ControllerSpec("raibert-craig", RAIBERT_CRAIG, False, False, "hfpc.control.raibert_craig:rc_blocks",
                   "Raibert and Craig (1981): PI force, PD position, gravity compensation"),
)
CONTROLLERS: Final = {spec.name: spec for spec in TABLE}
NAMES: Final = tuple(CONTROLLERS)
NETWORK_CONTROLLERS: Final = tuple(spec.name for spec in TABLE if spec.network)
"""The controllers whose torque includes the RBF network's W^T zeta."""
