"""Hopf bifurcation at the flutter load under a dead load (Sec. 6 of the paper), for general N.

The reduced field f(x) on x = [theta, thetadot] (X eliminated through the constraint; valid where
X is cyclic: skate, or violin bow with beta0 = 0) is analytic, and the model is written so that it
accepts complex arguments. The first Lyapunov coefficient follows Kuznetsov's formula (the
paper's Eq. (91)),

    l1 = Re(<p, C(q, q, qb)> - 2 <p, B(q, J^-1 B(q, qb))> + <p, B(qb, (2 i w0 - J)^-1 B(q, q))>)
         / (2 w0),

with J q = i w0 q, J^T p = -i w0 p, <q, q> = 1, <p, q> = 1 (``lyapunov_formula``), and the
multilinear forms B and C of the field by Cauchy's integral of g(t) = f(x0 + t u) on a circle (an
FFT of samples), exact to rounding.

The linear part comes from the quadratic pencil T(lambda) = lambda^2 Me + lambda Ce + Ke of the
column in the coordinates theta (``theta_pencil``): Me = E^T M E, Ce = E^T C E,
Ke = E^T (K + pG) restricted to theta, with qdot = E thetadot, E = [I; -w_theta^T / w_X], so that
J = [[0, I], [-Me^-1 Ke, -Me^-1 Ce]]. J itself is never formed: its norm is omega_max^2 of the
chain (5e9 at N = 60), and its dense eigenvalues lose the flutter pair's digits for long chains
(``nhfmu.analysis.pencil``). With the right and left null vectors x, z of T(i w0):
    q = [x; i w0 x],   p = [-i w0 Me z + Ce z; Me z],
the solves of Kuznetsov's formula go through Ke = T(0) and T(2 i w0), and the crossing speed is
first-order perturbation theory,
    d lambda / dF = -z^H T_F x / z^H T'(i w0) x,
T_F the derivative of the pencil's matrices along the branch of equilibria (the tangent
d theta0/dF = -Ke^-1 w_theta / w_X, zero on the straight column; p0 = F / w_X), by the complex
step.

Where the numbers cannot be trusted (an ill-conditioned or near-double critical eigenvalue, another
eigenvalue on the imaginary axis, a resonance at 0 or 2 i w0, or l1 lost in the cancellation of
its terms), ``HopfPoint.trusted`` is False, ``caveat`` says why and ``kind`` gives no verdict.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..physics.model import Column, x_is_cyclic
from ..physics.parameters import Parameters
from ._blas import single_blas_thread
from .equilibria import equilibrium
from .pencil import QuadraticPencil
from .stability import critical_loads, linear_model, straight_spectrum

#: samples on the Cauchy circle, and its radius in units of the direction's largest component
#: (aliasing from the 16th-order terms: (0.1 / R)^16 for a field analytic on |t| < R / |u|)
CAUCHY_POINTS = 16
CAUCHY_RADIUS = 0.1
#: the critical eigenvalue must have this relative accuracy (condition number x eps) at least
TRUST_RTOL = 1e-8
#: l1 is the sum of three terms; it is no verdict where it is below this fraction of them
CANCELLATION_RTOL = 1e-6
#: a real eigenvalue nearer the imaginary axis than the refined critical pair by this much (1/s):
#: no Hopf point
NEARER_MARGIN = 1e-3

Field = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class HopfPoint:
    """The Hopf analysis at the critical dead load F_cr."""

    F: float  # critical dead load
    x0: np.ndarray  # the equilibrium [theta, thetadot = 0]
    omega: float  # w0 of the critical pair +-i w0
    eigenvalues: np.ndarray  # all 2N eigenvalues of J at F_cr
    crossing_speed: float  # d Re(lambda) / dF at F_cr
    lyapunov: float  # first Lyapunov coefficient l1
    q: np.ndarray  # right eigenvector, <q, q> = 1
    p: np.ndarray  # adjoint eigenvector, <p, q> = 1
    condition: float = 1.0  # relative condition number of the critical eigenvalue
    caveat: str = ""  # why the numbers cannot be trusted ("" where they can)

    @property
    def trusted(self) -> bool:
        """Whether the crossing speed and l1 carry their digits (see the module's notes)."""
        return not self.caveat

    @property
    def kind(self) -> str:
        """'supercritical' (l1 < 0: a stable cycle is born), 'subcritical' (l1 > 0),
        'degenerate', or 'not trusted' (``caveat`` says why)."""
        if not self.trusted:
            return "not trusted"
        if self.lyapunov < 0:
            return "supercritical"
        return "subcritical" if self.lyapunov > 0 else "degenerate"

    def cycle_amplitude(self, F: float) -> np.ndarray:
        """Normal-form amplitude of each x_j on the limit cycle at load F (Kuznetsov):
        |z|^2 = -Re(lambda)'(F - F_cr) / (l1 w0), amplitude_j = 2 |q_j| |z|."""
        r2 = -self.crossing_speed * (F - self.F) / (self.lyapunov * self.omega)
        return 2.0 * np.abs(self.q) * math.sqrt(r2) if r2 > 0 else np.full(len(self.q), np.nan)


# --- a general field: derivatives and Kuznetsov's formula -----------------------------------
def jacobian(field: Field, x0) -> np.ndarray:
    """J = df/dx of ``field`` at x0, by the complex step (exact to rounding)."""
    n = len(x0)
    h = 1e-30
    J = np.empty((n, n))
    for k in range(n):
        x = np.asarray(x0, dtype=complex).copy()
        x[k] += 1j * h
        J[:, k] = field(x).imag / h
    return J


def directional_derivatives(
    field: Field, x0, u, orders=(2, 3), odd: bool = False
) -> dict[int, np.ndarray]:
    """d^k/dt^k f(x0 + t u) at t = 0 for complex u, by Cauchy's integral on |t| = r. ``odd``:
    f(x0 - v) = -f(x0 + v) (a symmetric column), so that half the circle gives the other half."""
    size = float(np.max(np.abs(u)))
    if size == 0.0:
        return {k: np.zeros(len(x0), dtype=complex) for k in orders}
    n = CAUCHY_POINTS
    r = CAUCHY_RADIUS / size
    t = r * np.exp(2j * np.pi * np.arange(n) / n)
    half = n // 2 if odd else n  # t[j + n/2] = -t[j]
    g = np.array([field(x0 + tj * u) for tj in t[:half]])
    if odd:
        g = np.concatenate([g, -g])
    coeff = np.fft.fft(g, axis=0) / n  # coeff[k] = a_k r^k
    return {k: math.factorial(k) * coeff[k] / r**k for k in orders}


def bilinear(field: Field, x0, u, v) -> np.ndarray:
    """B(u, v) = (D^2 f (u + v) - D^2 f (u - v)) / 4."""
    return (
        directional_derivatives(field, x0, u + v, (2,))[2]
        - directional_derivatives(field, x0, u - v, (2,))[2]
    ) / 4.0


def trilinear(field: Field, x0, u, v, w) -> np.ndarray:
    """C(u, v, w) = (1/24) sum_{s, t = +-1} s t D^3 f (u + s v + t w) (D^3 f is odd)."""
    total = 0.0
    for s in (1.0, -1.0):
        for t in (1.0, -1.0):
            total = total + s * t * directional_derivatives(field, x0, u + s * v + t * w, (3,))[3]
    return total / 24.0


@dataclass(frozen=True)
class LyapunovTerms:
    """The three terms of Kuznetsov's formula, each already divided by 2 w0: l1 is their sum."""

    cubic: float  # Re <p, C(q, q, qb)> / (2 w0)
    zero_mode: float  # -2 Re <p, B(q, J^-1 B(q, qb))> / (2 w0)
    double_mode: float  # Re <p, B(qb, (2 i w0 - J)^-1 B(q, q))> / (2 w0)

    @property
    def value(self) -> float:
        return self.cubic + self.zero_mode + self.double_mode

    @property
    def size(self) -> float:
        """The sum of the terms' magnitudes (what l1 may lose to cancellation)."""
        return abs(self.cubic) + abs(self.zero_mode) + abs(self.double_mode)


def lyapunov_formula(
    field: Field,
    x0,
    omega: float,
    q,
    p,
    solve_zero: Callable[[np.ndarray], np.ndarray],
    solve_double: Callable[[np.ndarray], np.ndarray],
    odd: bool = False,
) -> LyapunovTerms:
    """Kuznetsov's formula for the field f at x0 with J q = i w0 q, J^T p = -i w0 p,
    <q, q> = 1, <p, q> = 1 (<a, b> = conj(a) . b); ``solve_zero(b)`` = J^-1 b and
    ``solve_double(b)`` = (2 i w0 - J)^-1 b. B and C come from nine directional derivatives:
    with q = a + i b, B(q, qb) = D^2 f[a] + D^2 f[b], B(q, q) = D^2 f[q] and
    C(q, q, qb) = (D^3 f[2q + qb] - D^3 f[2q - qb] - 2 D^3 f[qb]) / 24,
    D^3 f[qb] = conj(D^3 f[q]). ``odd``: f(x0 - v) = -f(x0 + v), where B vanishes identically
    (the straight column, beta0 = 0: its mirror symmetry) and three odd directional derivatives
    on half circles suffice."""
    q = np.asarray(q, dtype=complex)
    qb = np.conj(q)
    if odd:
        d3 = [directional_derivatives(field, x0, u, (3,), odd=True)[3] for u in (q, 2 * q + qb)]
        d3_minus = directional_derivatives(field, x0, 2 * q - qb, (3,), odd=True)[3]
        C_qqqb = (d3[1] - d3_minus - 2 * np.conj(d3[0])) / 24.0
        return LyapunovTerms(float(np.real(np.vdot(p, C_qqqb))) / (2.0 * omega), 0.0, 0.0)
    along_q = directional_derivatives(field, x0, q, (2, 3))
    B_qq = along_q[2]
    B_qqb = (
        directional_derivatives(field, x0, q.real, (2,))[2]
        + directional_derivatives(field, x0, q.imag, (2,))[2]
    )
    C_qqqb = (
        directional_derivatives(field, x0, 2 * q + qb, (3,))[3]
        - directional_derivatives(field, x0, 2 * q - qb, (3,))[3]
        - 2 * np.conj(along_q[3])
    ) / 24.0
    h11 = solve_zero(B_qqb)
    h20 = solve_double(B_qq)
    scale = 1.0 / (2.0 * omega)
    return LyapunovTerms(
        float(np.real(np.vdot(p, C_qqqb))) * scale,
        -2.0 * float(np.real(np.vdot(p, bilinear(field, x0, q, h11)))) * scale,
        float(np.real(np.vdot(p, bilinear(field, x0, qb, h20)))) * scale,
    )


def first_lyapunov(field: Field, x0, J=None):
    """(l1, w0, q, p, eigenvalues of J) of a field with a pair of eigenvalues on the imaginary
    axis at x0, from its dense Jacobian (the complex step): for small systems. The column's
    Hopf analysis is ``hopf_point``."""
    J = jacobian(field, x0) if J is None else np.asarray(J, dtype=float)
    lam, right = np.linalg.eig(J)
    k = int(np.argmin(np.abs(lam.real) - 1e-3 * (lam.imag > 0)))  # nearest the axis, Im > 0
    if lam[k].imag < 0:
        k = int(np.argmin(np.abs(lam - np.conj(lam[k]))))
    w0 = float(lam[k].imag)
    q = right[:, k] / np.linalg.norm(right[:, k])
    lam_t, left = np.linalg.eig(J.T)
    p = left[:, int(np.argmin(np.abs(lam_t + 1j * w0)))]
    p = p / np.conj(np.vdot(p, q))  # <p, q> = 1
    n = len(x0)
    terms = lyapunov_formula(
        field,
        np.asarray(x0, dtype=float),
        w0,
        q,
        p,
        lambda b: np.linalg.solve(J, b),
        lambda b: np.linalg.solve(2j * w0 * np.eye(n) - J, b),
    )
    return terms.value, w0, q, p, lam


# --- the column -----------------------------------------------------------------------------
def theta_pencil(column: Column, q, p) -> QuadraticPencil:
    """The pencil of the linearized column in the coordinates theta at the configuration
    q = [theta, X] with reaction p (real, or complex for the complex step): valid where X is
    cyclic (its column of K + pG is zero)."""
    N = column.N
    w = column.constraint_vector(q)
    E = np.vstack([np.eye(N), -w[None, :N] / w[N]])  # qdot = E thetadot
    M = column.inertia.matrix(q[:N])
    C = column.damping.matrix(q[:N])
    Kp = column.stiffness_matrix() + p * column.constraint_gradient(q)
    return QuadraticPencil(E.T @ M @ E, E.T @ C @ E, E.T @ Kp[:, :N])


def _branch_derivative(column: Column, q0, F: float, pencil: QuadraticPencil):
    """(dMe, dCe, dKe)/dF along the branch of equilibria at F, by the complex step."""
    N = column.N
    w = column.constraint_vector(q0)
    dtheta = -np.linalg.solve(pencil.K, w[:N] / w[N])  # the equilibrium's tangent
    h = 1e-30
    qc = np.asarray(q0, dtype=complex) + 1j * h * np.append(dtheta, 0.0)
    pc = (F + 1j * h) / column.constraint_vector(qc)[N]  # p = F / w_X (dead load)
    moved = theta_pencil(column, qc, pc)
    return tuple(A.imag / h for A in (moved.M, moved.C, moved.K))


def _caveat(pencil, triplet, kappa, lam_all, terms: LyapunovTerms) -> str:
    """Why the Hopf point's numbers cannot be trusted, or ''."""
    lam_c = triplet.value
    w0 = abs(lam_c.imag)
    eps = np.finfo(float).eps
    if kappa * eps > TRUST_RTOL:
        return (
            f"the critical eigenvalue is ill-conditioned (condition number {kappa:.3g}: "
            "near a double eigenvalue or a strongly non-normal pencil)"
        )
    others = np.delete(lam_all, np.argsort(np.abs(lam_all - lam_c))[:1])
    others = np.delete(others, np.argsort(np.abs(others - np.conj(lam_c)))[:1])
    scale = max(w0, 1e-300)
    if np.any(others.real >= -1e-9 * np.maximum(np.abs(others), scale)):
        return "another eigenvalue is on the imaginary axis or beyond it"
    for where, name in ((0.0, "0"), (2j * w0, "2 i omega0")):
        if np.min(np.abs(others - where)) < 1e-8 * scale:
            return f"an eigenvalue at {name} (a resonance of the normal form)"
    if abs(terms.value) < CANCELLATION_RTOL * terms.size:
        return "l1 is lost in the cancellation of its terms (a degenerate Hopf point)"
    return ""


@single_blas_thread
def hopf_point(params: Parameters, F_cr: float | None = None) -> HopfPoint | None:
    """The Hopf analysis at the flutter load (dead loading where X is cyclic), or None where it
    does not apply (spring loading, no flutter, or no damping: the paper excludes Hopf there; or
    a real eigenvalue is nearer the imaginary axis at ``F_cr`` than the critical pair, refined on
    the pencil, by more than NEARER_MARGIN).

    The verdict does not depend on the machine's rounding where the digits do: where the critical
    eigenvalue's condition number times eps exceeds TRUST_RTOL (kappa ~ 1e8 and above, e.g.
    Fig. 13's xi-tilde with c_i = 421.7 alone: kappa 9.5e7), the result is a HopfPoint with
    ``trusted`` False and the caveat "ill-conditioned", ``kind`` "not trusted": its crossing speed
    and l1 are no verdict, however they came out on this machine."""
    if not x_is_cyclic(params):  # f on [theta, thetadot] is exact only then
        return None
    if F_cr is None:
        loads = critical_loads(params, divergence=False)
        if loads.flutter is None:
            return None
        F_cr = loads.flutter_control
    at = params.replace(F=F_cr)
    column = Column(at)
    if np.all(column.damping.matrix(np.zeros(params.N)) == 0.0):
        return None
    N = params.N
    eq = equilibrium(at)
    lam_all = (
        straight_spectrum(at).copy() if at.beta0 == 0.0 else linear_model(at, eq).eigenvalues()
    )
    pencil = theta_pencil(column, eq.q, eq.p)
    pairs = lam_all[lam_all.imag > 0]
    if pairs.size == 0:
        return None
    # the pair nearest the axis, refined on the pencil: the dense eigenvalues carry few digits
    # where they are ill-conditioned (at kappa ~ 1e8 the pair moved from 1.09i to 1.76i between
    # machines, and a real eigenvalue seemed nearer the axis than it on one of them)
    triplet = pencil.refine(complex(pairs[np.argmin(np.abs(pairs.real))]))
    lam_c, x, z = triplet.value, triplet.right, triplet.left
    w0 = float(lam_c.imag)
    reals = lam_all[lam_all.imag == 0].real
    nearer = reals.size and np.abs(reals).min() < abs(lam_c.real) - NEARER_MARGIN
    if not w0 > 0.0 or nearer:  # a real eigenvalue nearest the axis: no pair crosses there
        return None
    # the crossing speed: first-order perturbation of the eigenvalue along the branch
    dM, dC, dK = _branch_derivative(column, eq.q, F_cr, pencil)
    dT = lam_c * lam_c * dM + lam_c * dC + dK
    crossing = float(np.real(-np.vdot(z, dT @ x) / np.vdot(z, pencil.derivative(lam_c) @ x)))
    # the eigenvectors of J at i w0 (Re lambda_c is zero to rounding at F_cr) and its solves
    s0 = 1j * w0
    q = np.concatenate([x, s0 * x])
    q /= np.linalg.norm(q)
    Mz = pencil.M @ z
    p = np.concatenate([np.conj(s0) * Mz + pencil.C.T @ z, Mz])
    p /= np.conj(np.vdot(p, q))  # <p, q> = 1

    def solve_zero(b):  # J^-1 b
        top = -np.linalg.solve(pencil.K, pencil.M @ b[N:] + pencil.C @ b[:N])
        return np.concatenate([top, b[:N]])

    def solve_double(b):  # (2 i w0 - J)^-1 b
        s = 2 * s0
        top = pencil.solve(s, pencil.M @ b[N:] + (s * pencil.M + pencil.C) @ b[:N])
        return np.concatenate([top, s * top - b[:N]])

    x0 = np.concatenate([eq.q[:N], np.zeros(N)])
    # beta0 = 0: the mirror image of a motion is a motion (theta -> -theta), f is odd
    odd = params.beta0 == 0.0
    terms = lyapunov_formula(column.reduced_field, x0, w0, q, p, solve_zero, solve_double, odd)
    kappa = pencil.condition(triplet)
    return HopfPoint(
        float(F_cr),
        x0,
        w0,
        lam_all,
        crossing,
        terms.value,
        q,
        p,
        kappa,
        _caveat(pencil, triplet, kappa, lam_all, terms),
    )


__all__ = [
    "CAUCHY_POINTS",
    "CAUCHY_RADIUS",
    "HopfPoint",
    "LyapunovTerms",
    "NEARER_MARGIN",
    "bilinear",
    "directional_derivatives",
    "first_lyapunov",
    "hopf_point",
    "jacobian",
    "lyapunov_formula",
    "theta_pencil",
    "trilinear",
]
