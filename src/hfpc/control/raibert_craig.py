"""Classical hybrid force/position control (Raibert and Craig, 1981): the baseline.

Task space of the paper: x1 along the wall normal (force-controlled), x2
vertical (position-controlled); selection matrix S = diag(1, 0). With the
nominal model's tip Jacobian H(q) and gravity G^(q) (Pinocchio, mass_scale
applied), the torque is

    tau = H^T (S f_F + (I - S) f_x) + G^(q)

    f_F,1 = F_s + kp_force (F_s - F) + ki_force I - kv_force dx1       [N]
    f_x,2 = kp_pos (x2s - x2) + kd_pos (dx2s - dx2)                     [N]

F is the measured contact force [N] (positive pushing into the wall), dx = H
dq the tip velocity [m/s], I = int (F_s - F) dt [N s] the force integral,
clamped to |ki_force I| <= integral_limit (anti-windup). S f_F only has an x1
entry and (I - S) f_x only an x2 entry, so the force vector is [f_F,1, f_x,2].
At rest in contact the x1 row balances H^T [f_F,1 - F, .] so F -> F_s; the
PD on x2 and the gravity compensation hold the height. There is no inertia
(operational-space) decoupling, no friction or disturbance model and no
adaptation: unknown torques are rejected only by the gains and the integral.

:meth:`RaibertCraigController.command` is pure; :meth:`advance` integrates I
once per physics step (explicit Euler with the command's force error).
Diagnostics reuse :class:`hfpc.control.law.Diagnostics`: ``r`` is the
velocity-level task error mapped to joints, ``H^-1 (dx - dx_d)`` with
``dx_d = [dF_s / kappa_nom, dx2s]`` [rad/s]; ``h_hat`` is G^; ``tau_e`` is the
force channel's torque ``H^T S f_F``; ``robust`` the position channel's
``H^T (I - S) f_x``; network, bound and Lyapunov fields are zero; ``dforce``
is the model estimate ``kappa_nom dx1`` [N/s].
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hfpc.control.bound import K_BOUND
from hfpc.control.law import Command, Diagnostics, Observation
from hfpc.control.projections import sigma_min_from_gram
from hfpc.control.references import Reference, check_reference_sizes
from hfpc.dynamics import Array, Dynamics
from hfpc.errors import ConfigError, check_nonnegative, check_positive


@dataclass(frozen=True)
class RaibertCraigParams:
    """Gains of the Raibert-Craig baseline (tuned once on the paper scenario, see README).

    kp_force [-] (N of command per N of force error, >= 0); ki_force [1/s]
    (>= 0); kv_force [N s/m] (>= 0): active damping along the wall normal;
    integral_limit [N] (>= 0): bound on |ki_force I|; kp_pos [N/m] (> 0) and
    kd_pos [N s/m] (>= 0): PD on x2; stiffness [N/m] (> 0): the NOMINAL wall
    kappa, used only for the diagnostics (r and dforce).
    """

    kp_force: float = 3.0
    ki_force: float = 300.0
    kv_force: float = 3000.0
    integral_limit: float = 400.0
    kp_pos: float = 1.0e5
    kd_pos: float = 2500.0
    stiffness: float = 1.0e4

    def __post_init__(self) -> None:
        units = {"kp_force": "", "ki_force": "1/s", "kv_force": "N s/m", "integral_limit": "N",
                 "kd_pos": "N s/m"}
        for name, unit in units.items():
            object.__setattr__(self, name, check_nonnegative(name, getattr(self, name), unit))
        object.__setattr__(self, "kp_pos", check_positive("kp_pos", self.kp_pos, "N/m"))
        object.__setattr__(self, "stiffness", check_positive("stiffness", self.stiffness, "N/m"))


class RaibertCraigController:
    """Hybrid force/position baseline for an n = m = 2 arm with s = 1 (force along x1).

    Same interface as :class:`hfpc.control.law.HybridForcePositionController`
    as far as the simulators and the episode runner use it: ``command``,
    ``advance``, ``reset``, ``reference``, ``dynamics``, ``W`` and ``phi``
    (both zeros: nothing adapts), ``state_dict``/``load_state``.
    """

    def __init__(
        self,
        params: RaibertCraigParams,
        dynamics: Dynamics,
        reference: Callable[[float], Reference],
    ) -> None:
        n, m = int(dynamics.n), int(dynamics.m)
        if n != 2 or m != 2:
            raise ConfigError(f"raibert-craig needs n = m = 2 (square H), got n={n}, m={m}")
        check_reference_sizes(reference, 2, 1, 2)
        self.params = params
        self.dynamics = dynamics
        self.reference = reference
        self.n, self.m, self.s = n, m, 1
        self.S = np.diag([1.0, 0.0])
        self._integral = 0.0

    @property
    def W(self) -> Array:
        """No network: zeros (1, n)."""
        return np.zeros((1, self.n))

    @property
    def phi(self) -> Array:
        """No adaptive bound: zeros (4,)."""
        return np.zeros(K_BOUND)

    @property
    def integral(self) -> float:
        """The force integral I = int (F_s - F) dt [N s]."""
        return self._integral

    def reset(self) -> None:
        """I = 0."""
        self._integral = 0.0

    def state_dict(self) -> dict[str, Array]:
        """{"integral": (1,)} as a copy."""
        return {"integral": np.array([self._integral])}

    def load_state(self, state: Mapping[str, ArrayLike]) -> None:
        """Restore a :meth:`state_dict`."""
        a = np.asarray(state["integral"], dtype=float)
        if a.shape != (1,) or not np.all(np.isfinite(a)):
            raise ConfigError(f"integral must be one finite number, got {a.tolist()}")
        self._integral = self._clamp(float(a[0]))

    def _clamp(self, value: float) -> float:
        p = self.params
        if p.ki_force == 0.0:
            return 0.0
        lim = p.integral_limit / p.ki_force
        return min(max(value, -lim), lim)

    def advance(self, cmd: Command, dt: float) -> None:
        """I += dt (F_s - F) with this command's force error, then the anti-windup clamp."""
        dt = check_positive("dt", dt, "s")
        self._integral = self._clamp(self._integral - dt * float(cmd.diagnostics.force_error[0]))

    def command(self, obs: Observation) -> Command:
        """Torque for one observation; does not change the force integral."""
        p = self.params
        q, dq, F = obs.q, obs.dq, obs.force
        if q.shape != (2,) or F.shape != (1,):
            raise ConfigError(
                f"obs must have q, dq of shape (2,) and force of shape (1,), got {q.shape} and {F.shape}"
            )
        ref = self.reference(obs.t)
        T = self.dynamics.terms(q, dq)
        H = T.H
        dx = H @ dq
        F_err = F - ref.F_s  # same sign convention as the paper's controller: F~ = F - F_s
        x_err = T.x - ref.x_s
        f_force = (
            float(ref.F_s[0]) - p.kp_force * float(F_err[0]) + p.ki_force * self._integral
            - p.kv_force * float(dx[0])
        )
        f_pos = -p.kp_pos * float(x_err[1]) - p.kd_pos * float(dx[1] - ref.dx_s[1])
        f = np.array([f_force, f_pos])
        tau_force = H.T @ (self.S @ f)
        tau_pos = H.T @ ((np.eye(2) - self.S) @ f)
        tau = tau_force + tau_pos + T.G
        dx_d = np.array([float(ref.dF_s[0]) / p.stiffness, float(ref.dx_s[1])])
        r = np.linalg.solve(H, dx - dx_d)
        zero = np.zeros(2)
        diag = Diagnostics(
            r=r, dq_r=dq - r, ddq_r=zero, h_hat=T.G, nn_out=zero, robust=tau_pos, tau_e=tau_force,
            beta_hat=0.0, zeta_max=0.0, w_norm=0.0, lyapunov=0.0, force_error=F_err, x_error=x_err,
            x=T.x.copy(), dforce=np.array([p.stiffness * float(dx[0])]),
            sigma_min=sigma_min_from_gram(H @ H.T),
        )
        return Command(tau=tau, diagnostics=diag, dW=np.zeros((1, 2)), dphi=np.zeros(K_BOUND))
