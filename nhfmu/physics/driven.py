"""The driven column of Sec. 7 (locomotion, Eq. (96)): bar rotations imposed, the block's X free.

The rotations theta(t) are prescribed (with their rates omega and accelerations alpha); what is
left of the column of ``nhfmu.physics.model.Column`` is its block coordinate X:

* the non-holonomic constraint a(q) . qdot = 0 gives the block velocity
  ``Xdot = -(a_theta . omega) / a_X`` (``Column.block_velocity``): a pure kinematic relation, in
  which no mass, stiffness or damping of the column appears (the paper's claim that the driven
  column moves like the free one, whatever its own properties);
* its time derivative gives ``Xddot = -(a_theta . alpha + qdot^T G qdot) / a_X``;
* the X-row of the Lagrange equations M qddot + h + C qdot + grad V + p a = Q_in gives the reaction
  ``p``, and the theta-rows the generalized forces Q_act the actuators must supply to impose the
  rotations (and from them the hinge torques).

The inertia M(q), damping C(q), potential V, constraint a(q) and the right-hand side R of the
Lagrange equations (``Column.lagrange_rhs``) are those of ``Column``. Fed with the free column's
own motion, the driven column returns the free column's reaction and zero actuator forces.

The stepper of the ``NonholonomicDriven`` FMU, which advances X over communication steps, is
``nhfmu.fmu.stepping.driven_stepper``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import Column, check_constraint
from .parameters import Parameters


@dataclass(frozen=True)
class DrivenState:
    """Everything at one instant of the driven column."""

    qdot: np.ndarray  # [omega, Xdot]
    qddot: np.ndarray  # [alpha, Xddot]
    p: float  # reaction of the constraint
    Q_act: np.ndarray  # generalized forces of the actuators on the theta coordinates
    torque: (
        np.ndarray
    )  # the hinge torques that realize Q_act (torque[i] turns bar i against bar i-1)
    E_kin: float
    E_pot: float
    dissipation: float  # power taken out by the viscous sources
    power_in: float  # power of the actuators and of F_in


class DrivenColumn:
    """The column of ``params`` with its rotations imposed (see the module docstring)."""

    def __init__(self, params: Parameters):
        self.params = params
        self.column = Column(params)
        self.N = params.N

    def block_velocity(self, theta, X, omega) -> float:
        """Xdot from the constraint at rotations ``theta``, block position X, rates ``omega``."""
        return float(self.column.block_velocity(np.append(theta, X), np.asarray(omega, float)))

    def evaluate(self, theta, X, omega, alpha, F_in: float = 0.0) -> DrivenState:
        """Everything at one instant of the prescribed motion (``theta``, ``omega``, accelerations
        ``alpha``, each of length N) with the block at X and the force ``F_in`` on it: a
        DrivenState."""
        col, N = self.column, self.N
        q = np.empty(N + 1)
        q[:N], q[N] = theta, X
        omega = np.asarray(omega, float)
        alpha = np.asarray(alpha, float)
        a = col.constraint_vector(q)
        check_constraint(a, q[N - 1], self.params.beta0)
        Xdot = -(a[:N] @ omega) / a[N]
        qdot = np.empty(N + 1)
        qdot[:N], qdot[N] = omega, Xdot
        Xddot = -(a[:N] @ alpha + qdot @ col.constraint_gradient(q) @ qdot) / a[N]
        qddot = np.empty(N + 1)
        qddot[:N], qddot[N] = alpha, Xddot
        M = col.inertia.matrix(q[:N])
        C = col.damping.matrix(q[:N])
        Q_in = np.zeros(N + 1)
        Q_in[N] = F_in
        R = col.lagrange_rhs(q, qdot, Q_in, C)
        Mq = M @ qddot
        p = (R[N] - Mq[N]) / a[N]
        Q_act = Mq[:N] + p * a[:N] - R[:N]
        torque = np.cumsum(Q_act[::-1])[
            ::-1
        ]  # Q_act = torque - shift(torque), as Column.generalized_input
        return DrivenState(
            qdot,
            qddot,
            float(p),
            Q_act,
            torque,
            float(0.5 * qdot @ M @ qdot),
            float(col.potential_energy(q)),
            float(qdot @ C @ qdot),
            float(Q_act @ omega + F_in * Xdot),
        )

    def tip(self, theta, X):
        """(x_L, y_L) at the rotations ``theta`` and block position X."""
        return self.column.tip(np.append(np.asarray(theta, float), float(X)))


__all__ = ["DrivenColumn", "DrivenState"]
