"""The suite's error model: how far apart two floating-point results of the same quantity may be
on any IEEE-754 machine (x86-64 with or without AVX2/FMA/AVX-512, aarch64; any BLAS kernel; glibc
or another libm), so that a tolerance follows from the numerics, never from one machine's run.

Every bound is relative to the quantity's ``scale`` (its largest magnitude, or a norm) and has a
safety factor of ``SAFETY`` for the constants the first-order bounds leave out:

* ``rounding(scale, operations, condition)``: one result computed by another order of operations
  (another BLAS kernel, FMA contraction, another libm's last bit):
  ``SAFETY * eps * condition * operations * scale`` (Higham's first-order bound of a computation
  of ``operations`` roundings on data of relative condition number ``condition``).
* ``integration(scale, rtol, horizon, period)``: the global error of an adaptive integrator that
  holds each step's local error to ``rtol * scale``, after ``horizon`` seconds:
  ``SAFETY * rtol * scale * (1 + horizon / period)``. On a stable equilibrium or an attracting
  limit cycle the errors across it decay; along a cycle the phase error (the period's) adds up
  once per ``period``: the bound grows linearly with the periods run. Without a cycle
  (``period=inf``) the bound does not grow: the motion contracts.
* ``implementations(...)``: two implementations of the same integrator, whose roundings differ,
  step apart as soon as one step-size decision differs (a step accepted in one, rejected in the
  other): from then on each is only within its own global error of the solution, so they are
  within the sum of both, ``2 * integration(...)``.
* ``eigenvalue(norm, condition)``: an eigenvalue from a backward-stable solver (LAPACK's QZ or
  QR, a Newton refinement) moves by ``SAFETY * eps * condition * norm`` between machines.

Where ``condition * eps`` is not small (an eigenvalue of condition number 1e8 has eight digits at
most), no digit is asserted: the test asserts the verdict the library gives a user there."""

from __future__ import annotations

import math

import numpy as np

EPS = float(np.finfo(float).eps)
#: the first-order bounds' left-out constants (the norms' dimension factors, the error
#: estimator's ratio to the true local error)
SAFETY = 10.0


def rounding(scale, operations: float = 1.0, condition: float = 1.0) -> float:
    """|a - b| of one quantity of magnitude ``scale`` computed in two orders of operations."""
    return SAFETY * EPS * condition * operations * float(np.max(np.abs(scale)))


def integration(scale, rtol: float, horizon: float = 0.0, period: float = math.inf) -> float:
    """The global error of an adaptive integrator at ``rtol`` after ``horizon`` seconds (on a
    limit cycle of ``period``: its phase error grows once per period)."""
    return SAFETY * rtol * float(np.max(np.abs(scale))) * (1.0 + horizon / period)


def implementations(scale, rtol: float, horizon: float = 0.0, period: float = math.inf) -> float:
    """|a - b| of two implementations of one adaptive integrator at ``rtol`` (their roundings
    differ): both within their global error of the solution."""
    return 2.0 * integration(scale, rtol, horizon, period)


def period(t, x) -> float:
    """The mean period of the upward crossings of x through its mean over samples ``(t, x)``
    (linearly interpolated), for the phase part of ``integration``; the whole span when x
    crosses fewer than twice (no cycle: the bound then grows no more than by its factor 2)."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float) - np.mean(x)
    k = np.flatnonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))
    crossings = t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])
    return float(np.diff(crossings).mean()) if len(crossings) > 2 else float(t[-1] - t[0])


def contracted() -> bool:
    """Whether the host's C builds may contract a*b + c into fused multiply-adds
    (NHFMU_EXTRA_CFLAGS asks for it: CI's second floating-point path). gcc at -std=c99 does not,
    so where C code cancels two equal products exactly, only such builds keep a rounding error."""
    from nhfmu.fmu.building.compiler import extra_cflags

    return any(f in ("-ffp-contract=fast", "-ffp-contract=on") for f in extra_cflags())


def eigenvalue(norm: float, condition: float = 1.0) -> float:
    """|lambda_a - lambda_b| of one eigenvalue of relative condition number ``condition`` of a
    matrix (pencil) of norm ``norm``, from two machines' backward-stable solvers."""
    return SAFETY * EPS * condition * norm


__all__ = [
    "EPS",
    "SAFETY",
    "contracted",
    "eigenvalue",
    "implementations",
    "integration",
    "period",
    "rounding",
]
