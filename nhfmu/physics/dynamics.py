"""Reference time integration of the nonlinear column (scipy's DOP853 on the state
[theta, X, omega]).

This is the plain, tight-tolerance path used to check everything else (the FMU, the Hopf normal
form, the energy ledger). The FMUs step the column on the C core (``nhfmu.fmu.stepping``); a
pythonfmu FMU built without a C compiler steps these equations (``ledger_derivative``) through
scipy's DOP853 (``nhfmu.fmu.stepping.reference_stepper``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .model import Column
from .parameters import Parameters

#: the paper's initial bar rate (theta_i(0) = 0, thetadot_i(0) = 1e-2)
DEFAULT_OMEGA0 = 0.01


def initial_state(params: Parameters, theta0=None, omega0=None, X0: float = 0.0) -> np.ndarray:
    """y0 = [theta, X, omega]; theta0 defaults to 0 and omega0 to the paper's 0.01 rad/s."""
    N = params.N
    theta = np.zeros(N) if theta0 is None else np.broadcast_to(np.asarray(theta0, float), (N,))
    omega = (
        np.full(N, DEFAULT_OMEGA0)
        if omega0 is None
        else np.broadcast_to(np.asarray(omega0, float), (N,))
    )
    return np.concatenate([theta, [float(X0)], omega])


@dataclass
class Trajectory:
    """Samples of a run: t, the state y = [theta, X, omega] (rows), and the accumulated energies."""

    params: Parameters
    t: np.ndarray
    y: np.ndarray  # shape (len(t), 2N + 1)
    E_diss: np.ndarray  # energy dissipated since t[0]
    W_in: np.ndarray  # work of the inputs since t[0]

    @property
    def theta(self):
        """Bar rotations, one row per sample (len(t) x N)."""
        return self.y[:, : self.params.N]

    @property
    def X(self):
        """Block position at each sample."""
        return self.y[:, self.params.N]

    @property
    def omega(self):
        """Bar rotation rates, one row per sample (len(t) x N)."""
        return self.y[:, self.params.N + 1 :]


def ledger_derivative(column: Column, z, Q_in=None) -> np.ndarray:
    """d/dt of z = [theta, X, omega, E_diss, W_in]: the state's derivative with the dissipated
    power and the power of the generalized input ``Q_in`` (None: no input), for the energy
    ledger."""
    N = column.N
    y = z[: 2 * N + 1]
    dy = column.state_derivative(y, Q_in)
    qdot = dy[: N + 1]
    power_in = Q_in @ qdot if Q_in is not None else 0.0
    return np.concatenate([dy, [column.dissipation_power(y[: N + 1], qdot), power_in]])


def integrate(
    params: Parameters,
    t_end: float,
    y0=None,
    t_eval=None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    inputs=None,
    column: Column | None = None,
) -> Trajectory:
    """Integrate from y0 (default: ``initial_state(params)``) over [0, t_end].

    ``inputs(t) -> (F_in, torque)`` gives the external force and hinge torques; the dissipated
    energy and the input work are integrated alongside, for the energy ledger."""
    column = column or Column(params)
    N = params.N
    y0 = initial_state(params) if y0 is None else np.asarray(y0, dtype=float)

    def rhs(t, z):
        Q = column.generalized_input(*inputs(t)) if inputs is not None else None
        return ledger_derivative(column, z, Q)

    sol = solve_ivp(
        rhs,
        (0.0, t_end),
        np.concatenate([y0, [0.0, 0.0]]),
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    if sol.status != 0:
        raise RuntimeError(f"integration failed at t = {sol.t[-1]:.6g}: {sol.message}")
    z = sol.y.T
    return Trajectory(params, sol.t, z[:, : 2 * N + 1], z[:, 2 * N + 1], z[:, 2 * N + 2])


__all__ = ["DEFAULT_OMEGA0", "Trajectory", "initial_state", "integrate", "ledger_derivative"]
