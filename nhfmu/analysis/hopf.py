"""Hopf bifurcation at the flutter load under a dead load (Sec. 6 of the paper), for general N.

The reduced field f(x) on x = [theta, thetadot] (X eliminated through the constraint; valid where
X is cyclic: skate, or violin bow with beta0 = 0) is analytic, and the model is written so that it
accepts complex arguments. Hence every derivative is exact to rounding:
* the Jacobian J by the complex step, J e_k = Im f(x0 + i h e_k) / h;
* the multilinear forms B and C of Kuznetsov's expansion by Cauchy's integral of
  g(t) = f(x0 + t u) on a circle (an FFT of samples), with polarization for mixed arguments.
The first Lyapunov coefficient then follows Kuznetsov's formula (the paper's Eq. (91)) with
J q = i w0 q, J^T p = -i w0 p, <q, q> = 1, <p, q> = 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics.model import Column, x_is_cyclic
from ..physics.parameters import Parameters
from ._blas import single_blas_thread
from .equilibria import equilibrium
from .stability import critical_loads

_CAUCHY_POINTS = 32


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

    @property
    def kind(self) -> str:
        """'supercritical' (l1 < 0: a stable cycle is born), 'subcritical' (l1 > 0) or
        'degenerate'."""
        if self.lyapunov < 0:
            return "supercritical"
        return "subcritical" if self.lyapunov > 0 else "degenerate"

    def cycle_amplitude(self, F: float) -> np.ndarray:
        """Normal-form amplitude of each x_j on the limit cycle at load F (Kuznetsov):
        |z|^2 = -Re(lambda)'(F - F_cr) / (l1 w0), amplitude_j = 2 |q_j| |z|."""
        r2 = -self.crossing_speed * (F - self.F) / (self.lyapunov * self.omega)
        return 2.0 * np.abs(self.q) * math.sqrt(r2) if r2 > 0 else np.full(len(self.q), np.nan)


def jacobian(column: Column, x0) -> np.ndarray:
    """J = df/dx of ``column.reduced_field`` at x0 (length 2N), by the complex step (exact to
    rounding); returns the 2N x 2N matrix."""
    n = len(x0)
    h = 1e-30
    J = np.empty((n, n))
    for k in range(n):
        x = np.asarray(x0, dtype=complex).copy()
        x[k] += 1j * h
        J[:, k] = column.reduced_field(x).imag / h
    return J


def directional_derivatives(column: Column, x0, u, orders=(2, 3)) -> dict[int, np.ndarray]:
    """d^k/dt^k f(x0 + t u) at t = 0 for complex u, by Cauchy's integral on |t| = r."""
    size = float(np.max(np.abs(u)))
    if size == 0.0:
        return {k: np.zeros(len(x0), dtype=complex) for k in orders}
    n = _CAUCHY_POINTS
    r = 0.1 / size
    t = r * np.exp(2j * np.pi * np.arange(n) / n)
    g = np.array([column.reduced_field(x0 + tj * u) for tj in t])
    coeff = np.fft.fft(g, axis=0) / n  # coeff[k] = a_k r^k
    return {k: math.factorial(k) * coeff[k] / r**k for k in orders}


def bilinear(column: Column, x0, u, v) -> np.ndarray:
    """B(u, v) = (D^2 f (u + v) - D^2 f (u - v)) / 4."""
    return (
        directional_derivatives(column, x0, u + v, (2,))[2]
        - directional_derivatives(column, x0, u - v, (2,))[2]
    ) / 4.0


def trilinear(column: Column, x0, u, v, w) -> np.ndarray:
    """C(u, v, w) = (1/24) sum_{s, t = +-1} s t D^3 f (u + s v + t w) (D^3 f is odd)."""
    total = 0.0
    for s in (1.0, -1.0):
        for t in (1.0, -1.0):
            total = total + s * t * directional_derivatives(column, x0, u + s * v + t * w, (3,))[3]
    return total / 24.0


def first_lyapunov(column: Column, x0, J=None):
    """(l1, w0, q, p, eigenvalues of J) at x0 (Kuznetsov, Eq. (91))."""
    J = jacobian(column, x0) if J is None else J
    lam, right = np.linalg.eig(J)
    k = int(
        np.argmin(np.abs(lam.real) - 1e-3 * (lam.imag > 0))
    )  # the pair nearest the axis, Im > 0
    if lam[k].imag < 0:
        k = int(np.argmin(np.abs(lam - np.conj(lam[k]))))
    w0 = float(lam[k].imag)
    q = right[:, k] / np.linalg.norm(right[:, k])
    lam_t, left = np.linalg.eig(J.T)
    j = int(np.argmin(np.abs(lam_t + 1j * w0)))
    p = left[:, j]
    p = p / np.conj(np.vdot(p, q))  # <p, q> = conj(p) . q = 1
    n = len(x0)
    qb = np.conj(q)
    B_qqb = bilinear(column, x0, q, qb)
    B_qq = bilinear(column, x0, q, q)
    term_c = trilinear(column, x0, q, q, qb)
    term_1 = bilinear(column, x0, q, np.linalg.solve(J, B_qqb))
    term_2 = bilinear(column, x0, qb, np.linalg.solve(2j * w0 * np.eye(n) - J, B_qq))
    l1 = np.real(np.vdot(p, term_c) - 2 * np.vdot(p, term_1) + np.vdot(p, term_2)) / (2 * w0)
    return float(l1), w0, q, p, lam


@single_blas_thread
def hopf_point(params: Parameters, F_cr: float | None = None) -> HopfPoint | None:
    """The Hopf analysis at the flutter load (dead loading where X is cyclic), or None where it
    does not apply (spring loading, no flutter, or no damping: the paper excludes Hopf there)."""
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
    x0 = np.concatenate([equilibrium(at).q[:N], np.zeros(N)])
    l1, w0, q, p, lam = first_lyapunov(column, x0)
    dF = 1e-5 * max(1.0, abs(F_cr))
    growth = []
    for F in (F_cr - dF, F_cr + dF):
        side = params.replace(F=F)
        xs = np.concatenate([equilibrium(side).q[:N], np.zeros(N)])
        ev = np.linalg.eigvals(jacobian(Column(side), xs))
        growth.append(ev[np.argmin(np.abs(ev - 1j * w0))].real)
    crossing = (growth[1] - growth[0]) / (2 * dF)
    order = np.lexsort((-lam.imag, -lam.real))
    return HopfPoint(float(F_cr), x0, w0, lam[order], float(crossing), l1, q, p)


__all__ = [
    "HopfPoint",
    "hopf_point",
    "first_lyapunov",
    "jacobian",
    "directional_derivatives",
    "bilinear",
    "trilinear",
]
