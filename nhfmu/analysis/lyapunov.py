"""The first Lyapunov coefficient against one damping source (the paper's Fig. 13), its sign
changes, and the direct simulation that tells a subcritical Hopf bifurcation from a supercritical
one.

Double pendulum (N = 2) with the paper's groups xi = [d~, M~_L, I~_rL, k~_1] and a single damping
source of magnitude r (the other three null). The flutter load comes from the closed form
(``closed_forms.flutter_load``), l1 from ``hopf.hopf_point`` there. Every function is pure
(numbers in, numbers out), so scans map over a cluster.

l1 < 0: supercritical (a stable cycle is born beyond F_cr, the straight column attracts every
start below it); l1 > 0: subcritical (below F_cr an unstable cycle surrounds the straight column:
starts inside it decay, starts outside it do not).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import ParameterError
from ..physics.dynamics import integrate
from ..physics.parameters import Parameters, from_dimensionless
from . import closed_forms
from .hopf import hopf_point

#: the paper's two sets of Fig. 13
XI_HAT = (0.5, 15.0, 15.0, 50.0)
XI_TILDE = (0.5, 1.0, 0.0, 1.0)
#: the damping sources in the order of the paper's c = [c~_tL, c~_rL, c~_i, c~_e]
SOURCES = ("ctL", "crL", "ci", "ce")


def single_damping(source: str, value: float) -> list[float]:
    """c = [c~_tL, c~_rL, c~_i, c~_e] with only ``source`` non-zero."""
    if source not in SOURCES:
        raise ParameterError("source", source, f"one of {', '.join(SOURCES)}")
    c = [0.0] * 4
    c[SOURCES.index(source)] = float(value)
    return c


def single_damping_case(xi, constraint: str, source: str, value: float) -> Parameters:
    """The double pendulum with the groups xi and ``source`` = ``value`` alone."""
    return from_dimensionless(xi, single_damping(source, value), N=2, constraint=constraint)


def lyapunov_coefficient(xi, constraint: str, source: str, value: float) -> float:
    """l1 at the flutter load with ``source`` = ``value`` alone; NaN where the Hopf theorem does
    not apply there (no flutter load, or another eigenvalue not in the left half-plane) or where
    ``hopf_point`` gives no verdict (not trusted: e.g. an ill-conditioned critical eigenvalue)."""
    c = single_damping(source, value)
    F_cr = float(closed_forms.flutter_load(xi, c))
    if not math.isfinite(F_cr):
        return math.nan
    hopf = hopf_point(from_dimensionless(xi, c, N=2, constraint=constraint), F_cr)
    if hopf is None or not hopf.trusted:
        return math.nan
    # all but the critical pair: the two eigenvalues nearest +-i w0
    pair = np.minimum(*(np.abs(hopf.eigenvalues - s * 1j * hopf.omega) for s in (1, -1)))
    others = hopf.eigenvalues.real[np.argsort(pair)[2:]]
    return hopf.lyapunov if np.all(others < 0) else math.nan


@dataclass(frozen=True)
class LyapunovScan:
    """l1 on a grid of one damping source, and every sign change, refined by root finding."""

    xi: tuple[float, ...]
    constraint: str
    source: str
    values: np.ndarray
    l1: np.ndarray
    sign_changes: tuple[float, ...]


def lyapunov_scan(xi, constraint: str, source: str, values, rtol: float = 1e-9) -> LyapunovScan:
    """l1 at each of ``values`` (increasing), each sign change between neighbours located by
    Brent's method to ``rtol``."""
    values = np.asarray(values, dtype=float)
    xi = tuple(float(v) for v in xi)

    def l1(v):
        return lyapunov_coefficient(xi, constraint, source, v)

    table = np.array([l1(v) for v in values])
    roots = []
    for j in range(len(values) - 1):
        a, b = table[j], table[j + 1]
        if np.isfinite(a) and np.isfinite(b) and a * b < 0:
            roots.append(brentq(l1, values[j], values[j + 1], rtol=rtol, xtol=1e-12))
    return LyapunovScan(xi, constraint, source, values, table, tuple(float(r) for r in roots))


# --- which side is right: a direct simulation ----------------------------------------------------
@dataclass(frozen=True)
class CriticalityRun:
    """A run of the nonlinear column at F = load_fraction F_cr from a start on the critical mode
    with |theta_1| = amplitude: its envelope of |theta_1| per period of the critical pair."""

    source: str
    value: float
    F_cr: float
    F: float
    lyapunov: float
    unstable_cycle: float  # |theta_1| of the normal form's unstable cycle at F (NaN if none)
    amplitude: float
    t: np.ndarray  # samples of the run
    theta1: np.ndarray
    envelope_t: np.ndarray  # one value per period
    envelope: np.ndarray

    @property
    def growth(self) -> float:
        """Envelope of the last period over that of the first (> 1: the motion does not decay)."""
        return float(self.envelope[-1] / self.envelope[0])


def criticality_run(
    xi,
    constraint: str,
    source: str,
    value: float,
    amplitude: float,
    load_fraction: float = 0.99,
    t_end: float = 120.0,
) -> CriticalityRun:
    """Integrate the nonlinear column (``physics.dynamics.integrate``) slightly below the flutter
    load from a start of size ``amplitude`` (|theta_1|) along the critical eigenvector."""
    params = single_damping_case(xi, constraint, source, value)
    F_cr = float(closed_forms.flutter_load(xi, single_damping(source, value)))
    hopf = hopf_point(params, F_cr)
    F = load_fraction * F_cr
    x0 = 2.0 * np.real(amplitude / (2.0 * abs(hopf.q[0])) * hopf.q)
    y0 = np.concatenate([x0[:2], [0.0], x0[2:]])
    period = 2.0 * math.pi / hopf.omega
    t = np.arange(0.0, t_end + 1e-9, period / 64)
    run = integrate(params.replace(F=F), t[-1], y0=y0, t_eval=t, rtol=1e-9, atol=1e-11)
    theta1 = run.theta[:, 0]
    periods = int(len(t) // 64)
    env = np.abs(theta1[: 64 * periods]).reshape(periods, 64).max(axis=1)
    return CriticalityRun(
        source,
        float(value),
        F_cr,
        F,
        hopf.lyapunov,
        float(hopf.cycle_amplitude(F)[0]),
        float(amplitude),
        run.t,
        theta1,
        (np.arange(periods) + 0.5) * period,
        env,
    )


__all__ = [
    "XI_HAT",
    "XI_TILDE",
    "SOURCES",
    "CriticalityRun",
    "LyapunovScan",
    "criticality_run",
    "lyapunov_coefficient",
    "lyapunov_scan",
    "single_damping",
    "single_damping_case",
]
