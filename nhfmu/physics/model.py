"""The nonlinear column of N rigid bars with a non-holonomic end constraint, for general N.

Everything here follows from the energies of Sec. 3 of the paper, with q = [theta_1..theta_N, X]:

* kinetic energy T = 1/2 sum_r w_r |v_r|^2 + 1/2 sum_i J_i thetadot_i^2 + 1/2 I_rL thetadot_N^2
  = 1/2 qdot^T M(q) qdot: the point weights w_r (bar masses, the device's mass), bar i's rotary
  inertia J_i about its mass point and the device's I_rL. Every material point r moves with
  v_r = sum_j A_rj thetadot_j e_perp(theta_j) + Xdot e_x, where the lever A_rj is l_j for the bars
  before the point's own bar, the point's distance from its hinge on its own bar, and 0 beyond.
  So M_theta theta[j,k] = mu_jk cos(theta_j - theta_k), M_theta X[j] = -s_j sin(theta_j),
  M_XX = total mass, with the constant mu = A^T W A and s = A^T w of the point weights W; the
  rotary inertias add the constant diag(J) + I_rL e_N e_N^T to the theta-theta block.
* the Rayleigh function F_d = 1/2 qdot^T C(q) qdot has the same chain form for its translational
  sources (c_e along each bar, integrated exactly by a two-point Gauss rule, which is exact for
  the quadratic integrand, and c_tL at the tip) plus the rotational c_i (hinges) and c_rL (tip).
* V = Xi(X) + 1/2 k_1 theta_1^2 + 1/2 sum_i k_i (theta_i - theta_{i-1})^2.
* the constraint a(q) . qdot = 0 (skate, Eq. (10); violin bow, Eq. (14) with the exact
  coefficient (L - X) sin(beta0) - sum_{i<N} l_i sin(beta0 - theta_i) of thetadot_N).

The Lagrange equations with the reaction p as multiplier read
    M qddot + h(q, qdot) + C qdot + grad V + p a = Q_in,      a . qdot = 0,
with h_theta_k = sum_j mu_kj sin(theta_k - theta_j) thetadot_j^2,
h_X = -sum_j s_j cos(theta_j) thetadot_j^2.
All functions accept complex arguments (used for exact Cauchy-integral derivatives in
nhfmu.analysis.hopf).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError, SingularConstraintError
from .parameters import SPECS, Parameters

_GAUSS = (0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0))


#: beta0 as a static evaluation takes it (``Column(params, beta0=...)``, the equilibria): the closed
#: interval. A parameter set keeps the open one, because at beta0 = +-pi/2 the straight start of a
#: skate, and every configuration of a violin bow, leaves Xdot undetermined (a_X = 0).
STATIC_BETA0 = replace(SPECS["beta0"], min_open=False, max_open=False)

#: a_X smaller than this fraction of max |a_i| counts as zero: the constraint cannot be solved for
#: Xdot
SINGULAR_CONSTRAINT_RTOL = 1e-9


def constraint_is_singular(a) -> bool:
    """Whether a(q) = [a_theta, a_X] leaves Xdot undetermined (a_X ~ 0, or not finite)."""
    a = np.asarray(a)
    return not abs(a[-1]) >= SINGULAR_CONSTRAINT_RTOL * np.abs(a).max()


def check_constraint(a, theta_N: float, beta0: float) -> None:
    """Raise SingularConstraintError, with the explanation, where ``constraint_is_singular(a)``."""
    if constraint_is_singular(a):
        raise SingularConstraintError(
            f"the constraint cannot be solved for Xdot: a_X = {np.real(a[-1]):.3g} "
            f"(theta_N + beta0 = {np.real(theta_N) + beta0:.6g} rad is at +-pi/2)"
        )


def x_is_cyclic(params: Parameters) -> bool:
    """X enters neither V's Hessian nor a(q): dead loading with a skate (any beta0), or with a
    violin bow at beta0 = 0 (its a_N carries (L - X) sin beta0 otherwise)."""
    return params.loading == "dead" and (params.constraint == "skate" or params.beta0 == 0.0)


def chain_form(N: int, lengths, bars, positions, weights):
    """mu = A^T W A, s = A^T w and the total weight for point weights on the chain.

    ``bars[r]`` (0-based) and ``positions[r]`` (distance from that bar's hinge) place point r."""
    lengths = np.asarray(lengths, dtype=float)
    bars = np.asarray(bars, dtype=int)
    positions = np.asarray(positions, dtype=float)
    weights = np.asarray(weights, dtype=float)
    cols = np.arange(N)
    levers = np.where(cols[None, :] < bars[:, None], lengths[None, :], 0.0)
    levers[np.arange(len(bars)), bars] = positions
    mu = levers.T @ (weights[:, None] * levers)
    return mu, levers.T @ weights, float(weights.sum())


def hinge_matrix(stiffness) -> np.ndarray:
    """The tridiagonal matrix of 1/2 sum_i k_i (theta_i - theta_{i-1})^2 with theta_0 = 0
    (Eq. (27))."""
    k = np.asarray(stiffness, dtype=float)
    N = len(k)
    K = np.zeros((N, N))
    K[np.arange(N), np.arange(N)] = k + np.append(k[1:], 0.0)
    K[np.arange(1, N), np.arange(N - 1)] = -k[1:]
    K[np.arange(N - 1), np.arange(1, N)] = -k[1:]
    return K


@dataclass
class ChainQuadratic:
    """A quadratic form 1/2 qdot^T Q(theta) qdot of chain type plus a constant theta-theta part."""

    mu: np.ndarray  # N x N, multiplies cos(theta_j - theta_k)
    s: np.ndarray  # N, the theta-X coupling -s_j sin(theta_j)
    total: float  # X-X entry
    rotational: np.ndarray  # N x N constant addition to the theta-theta block

    def matrix(self, theta) -> np.ndarray:
        """The (N+1) x (N+1) matrix Q(theta) of the form at the bar angles ``theta`` (length N;
        real or complex)."""
        N = len(theta)
        diff = theta[:, None] - theta[None, :]
        Q = np.empty((N + 1, N + 1), dtype=np.result_type(theta, float))
        Q[:N, :N] = self.mu * np.cos(diff) + self.rotational
        Q[:N, N] = Q[N, :N] = -self.s * np.sin(theta)
        Q[N, N] = self.total
        return Q


class Column:
    """The column of a parameter set: constant chain data, and the state-dependent terms of its
    EOM.

    ``beta0`` replaces ``params.beta0`` in the constraint (checked against ``STATIC_BETA0``, which
    admits +-pi/2): for static evaluations such as the equilibria of the paper's Fig. 7. The
    simulations and the FMUs build their column from the parameters alone."""

    def __init__(self, params: Parameters, beta0: float | None = None):
        self.params = params
        self.beta0 = params.beta0 if beta0 is None else STATIC_BETA0.check(beta0)
        N = self.N = params.N
        l, m, d = (np.asarray(v, dtype=float) for v in (params.l, params.m, params.d))
        self.l, self.L = l, float(l.sum())
        bars = np.arange(N)
        # inertia: bar masses at d_i, the device mass at the tip, the bars' rotary inertias J_i
        # and the device's on the theta diagonal (a J_i = 0 adds an exact +0.0), the block
        mu, s, total = chain_form(
            N, l, np.append(bars, N - 1), np.append(d, l[-1]), np.append(m, params.ML)
        )
        rot = np.diag(np.asarray(params.J, dtype=float))
        rot[-1, -1] += params.IrL
        self.inertia = ChainQuadratic(mu, s, total + params.MX, rot)
        # translational damping: c_e along each bar (2-point Gauss, exact) and c_tL at the tip
        gauss_bars = np.repeat(bars, 2)
        gauss_pos = np.concatenate([[g * li for g in _GAUSS] for li in l])
        gauss_w = params.ce * np.repeat(l / 2.0, 2)
        mu_c, s_c, total_c = chain_form(
            N,
            l,
            np.append(gauss_bars, N - 1),
            np.append(gauss_pos, l[-1]),
            np.append(gauss_w, params.ctL),
        )
        rot_c = params.ci * hinge_matrix(np.ones(N))
        rot_c[-1, -1] += params.crL
        self.damping = ChainQuadratic(mu_c, s_c, total_c, rot_c)
        self.hinge_stiffness = hinge_matrix(params.k)
        self.spring = params.loading == "spring"
        self.violin = params.constraint == "violin"
        self.sin_b, self.cos_b = np.sin(self.beta0), np.cos(self.beta0)
        self._check_mass()

    def _check_mass(self):
        """Every rotation and the block must carry inertia: the mass matrix at the straight
        configuration must admit a Cholesky factorization with no vanishing pivot."""
        M = self.inertia.matrix(np.zeros(self.N))
        try:
            pivots = np.diag(np.linalg.cholesky(M)) ** 2
        except np.linalg.LinAlgError:
            pivots = np.zeros(1)
        if pivots.min() <= 1e-13 * np.abs(np.diag(M)).max():
            raise ParameterError(
                "m, d, J, ML, IrL",
                None,
                "masses and lever arms that give every bar rotation some inertia: these "
                "give a singular (or too ill-conditioned) mass matrix; e.g. m[i] > 0 with "
                "d[i] > 0, J[i] > 0, or ML > 0 / IrL > 0 beyond bar i",
            )

    # --- energies ------------------------------------------------------------------------
    def potential_energy(self, q):
        """V(q) at q = [theta, X]: the hinge springs plus the load's Xi(X)."""
        theta, X = q[: self.N], q[self.N]
        elastic = 0.5 * theta @ self.hinge_stiffness @ theta
        p = self.params
        return elastic + (0.5 * p.K * (X - p.Delta) ** 2 if self.spring else -p.F * X)

    def potential_gradient(self, q):
        """dV/dq at q = [theta, X] (length N + 1)."""
        theta, X = q[: self.N], q[self.N]
        p = self.params
        load = p.K * (X - p.Delta) if self.spring else -p.F + 0.0 * X  # 0 X keeps a complex dtype
        return np.append(self.hinge_stiffness @ theta, load)

    def stiffness_matrix(self):
        """K = d^2 V / dq^2 (constant, Eq. (33))."""
        N = self.N
        K = np.zeros((N + 1, N + 1))
        K[:N, :N] = self.hinge_stiffness
        K[N, N] = self.params.K if self.spring else 0.0
        return K

    def kinetic_energy(self, q, qdot):
        """T = 1/2 qdot^T M(q) qdot at q = [theta, X], qdot = [omega, Xdot]."""
        return 0.5 * qdot @ self.inertia.matrix(q[: self.N]) @ qdot

    def dissipation_power(self, q, qdot):
        """2 F_d: the power the four viscous sources take out."""
        return qdot @ self.damping.matrix(q[: self.N]) @ qdot

    # --- kinematics ----------------------------------------------------------------------
    def tip(self, q):
        """(x_L, y_L), the position of the constrained end at q = [theta, X]."""
        theta = q[: self.N]
        return q[self.N] + self.l @ np.cos(theta), self.l @ np.sin(theta)

    def constraint_vector(self, q):
        """a(q) of a(q) . qdot = 0."""
        N, l, theta = self.N, self.l, q[: self.N]
        a = np.empty(N + 1, dtype=np.result_type(q, float))
        if self.violin:
            b0 = self.beta0
            inner = l[:-1] * np.sin(b0 - theta[:-1])
            a[: N - 1] = inner
            a[N - 1] = (self.L - q[N]) * self.sin_b - inner.sum()
            a[N] = self.cos_b
        else:
            phi = theta[-1] + self.beta0
            a[:N] = l * np.sin(phi - theta)
            a[N] = np.cos(phi)
        return a

    def constraint_gradient(self, q):
        """G = da/dq (the geometric stiffness matrix of Eq. (35) at an equilibrium)."""
        N, l, theta = self.N, self.l, q[: self.N]
        G = np.zeros((N + 1, N + 1), dtype=np.result_type(q, float))
        idx = np.arange(N - 1)
        if self.violin:
            c = l[:-1] * np.cos(self.beta0 - theta[:-1])
            G[idx, idx] = -c
            G[N - 1, idx] = c
            G[N - 1, N] = -self.sin_b
        else:
            phi = theta[-1] + self.beta0
            c = l[:-1] * np.cos(phi - theta[:-1])
            G[idx, idx] = -c
            G[idx, N - 1] = c
            G[N, N - 1] = -np.sin(phi)
        return G

    def block_velocity(self, q, omega):
        """Xdot from the constraint, given the bar rates omega."""
        a = self.constraint_vector(q)
        check_constraint(a, q[self.N - 1], self.beta0)
        return -(a[: self.N] @ omega) / a[self.N]

    # --- dynamics --------------------------------------------------------------------------
    def generalized_input(self, F_in=0.0, torque=None):
        """Q_in of a force F_in on the block and torques at the hinges (torque[i] turns bar i
        against bar i-1, the block for i = 1)."""
        Q = np.zeros(self.N + 1)
        if torque is not None:
            tau = np.asarray(torque, dtype=float)
            Q[: self.N] = tau - np.append(tau[1:], 0.0)
        Q[self.N] = F_in
        return Q

    def lagrange_rhs(self, q, qdot, Q_in=None, C=None):
        """R = Q_in - h(q, qdot) - C qdot - grad V, so that the Lagrange equations read
        M qddot + p a = R (``C``: the damping matrix at q, if already at hand)."""
        N = self.N
        theta, omega = q[:N], qdot[:N]
        C = self.damping.matrix(theta) if C is None else C
        w2 = omega * omega
        R = -(C @ qdot) - self.potential_gradient(q)
        R[:N] -= (self.inertia.mu * np.sin(theta[:, None] - theta[None, :])) @ w2
        R[N] += self.inertia.s @ (np.cos(theta) * w2)
        if Q_in is not None:
            R += Q_in
        return R

    def accelerations(self, q, qdot, Q_in=None):
        """qddot and the reaction p from the bordered system
        ``[M a; a^T 0] [qddot; p] = [R; -qdot^T G qdot]`` with R of ``lagrange_rhs``."""
        N = self.N
        A = np.zeros((N + 2, N + 2), dtype=np.result_type(q, qdot, float))
        A[: N + 1, : N + 1] = self.inertia.matrix(q[:N])
        A[: N + 1, N + 1] = A[N + 1, : N + 1] = self.constraint_vector(q)
        rhs = np.empty(N + 2, dtype=A.dtype)
        rhs[: N + 1] = self.lagrange_rhs(q, qdot, Q_in)
        rhs[N + 1] = -qdot @ self.constraint_gradient(q) @ qdot
        sol = np.linalg.solve(A, rhs)
        return sol[: N + 1], sol[N + 1]

    def state_derivative(self, y, Q_in=None):
        """d/dt of the integration state y = [theta, X, omega] (Xdot eliminated by the constraint,
        which therefore holds to rounding at every instant)."""
        N = self.N
        q, omega = y[: N + 1], y[N + 1 :]
        qdot = np.append(omega, self.block_velocity(q, omega))
        qddot, _ = self.accelerations(q, qdot, Q_in)
        return np.concatenate([qdot, qddot[:N]])

    def reduced_field(self, x):
        """f(x) on x = [theta, thetadot] with X = 0 (Sec. 6; exact where X is cyclic)."""
        N = self.N
        y = np.concatenate([x[:N], np.zeros(1, dtype=np.result_type(x, float)), x[N:]])
        dy = self.state_derivative(y)
        return np.concatenate([dy[:N], dy[N + 1 :]])

    def observe(self, y, Q_in=None):
        """Velocities, reaction, tip, energies and the constraint residual at state y."""
        N = self.N
        q, omega = y[: N + 1], y[N + 1 :]
        qdot = np.append(omega, self.block_velocity(q, omega))
        _, p = self.accelerations(q, qdot, Q_in)
        xL, yL = self.tip(q)
        return {
            "qdot": qdot,
            "p": p,
            "xL": xL,
            "yL": yL,
            "E_kin": self.kinetic_energy(q, qdot),
            "E_pot": self.potential_energy(q),
            "dissipation": self.dissipation_power(q, qdot),
            "constraint_residual": abs(self.constraint_vector(q) @ qdot),
        }


__all__ = [
    "SINGULAR_CONSTRAINT_RTOL",
    "STATIC_BETA0",
    "ChainQuadratic",
    "Column",
    "chain_form",
    "check_constraint",
    "constraint_is_singular",
    "hinge_matrix",
    "x_is_cyclic",
]
