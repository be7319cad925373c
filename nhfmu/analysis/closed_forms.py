"""Closed forms for the double pendulum (N = 2, beta0 = 0), vectorized over parameter points.

The characteristic polynomial rho_0 W^4 + ... + rho_4 of det(MM W^2 + CC W + KK + p GG) follows
from the Cayley-Hamilton identity det(A + B) = det A + det B + tr A tr B - tr(AB) for 2 x 2
matrices (Eq. (61)), written out entry by entry. Here MM, CC are the 2 x 2 blocks of the
dimensionless inertia and damping matrices, built by the same chain-form rule as the general-N
model (nhfmu.physics.model), written out for two uniform bars so that whole arrays of parameter
points are evaluated at once.

rho_2 and rho_3 are affine in p, so the Routh-Hurwitz flutter condition D_3 = 0 (Eq. (65))
is a quadratic in p: the flutter load is its first positive root. Without damping D_3 vanishes
identically and the loads come from rho_2^2 = 4 rho_0 rho_4 (Eq. (68)): P0 and D0. The
Ziegler limit of vanishing damping along a direction phi of the 4-sphere of c = [c_tL, c_rL, c_i,
c_e] is the same quadratic with rho_1, rho_3 of the unit direction and rho_2 of the undamped system.
"""

from __future__ import annotations

import numpy as np


def _blocks(xi, c):
    """Entries of the dimensionless MM, CC (symmetric) and KK for xi = [d~, M~_L, I~_rL, k~_1] and
    c = [c~_tL, c~_rL, c~_i, c~_e], as arrays broadcast over the parameter points."""
    d, ML, I, k1 = (np.asarray(x, dtype=float) for x in xi)
    ctL, crL, ci, ce = (np.asarray(x, dtype=float) for x in c)
    l = m = 0.5  # two bars of length L/2 and mass M/2, the mass of bar i at d~ l from hinge i
    # inertia chain form mu_jk = sum_r w_r A_rj A_rk: bar masses, the tip mass, the tip inertia
    M = (
        m * (d * l) ** 2 + m * l**2 + ML * l**2,
        m * l * (d * l) + ML * l * l,
        m * (d * l) ** 2 + ML * l**2 + I,
    )
    # damping: c_e along the bars (int_0^l s^2 ds = l^3/3, ...), c_tL at the tip, c_i at the
    # hinges, c_rL
    C = (
        ce * (l**3 / 3 + l**3) + ctL * l**2 + 2 * ci,
        ce * l**3 / 2 + ctL * l**2 - ci,
        ce * l**3 / 3 + ctL * l**2 + ci + crL,
    )
    return M, C, k1


def rho_coefficients(xi, c, p):
    """rho_0 .. rho_4 (stacked on the last axis) at reaction p~ (Eq. (61)), with
    KK + p GG = [[1 + k1 - p l, -1 + p l], [-1, 1]] (skate; the violin bow's transpose has the same
    traces)."""
    (M11, M12, M22), (C11, C12, C22), k1 = _blocks(xi, c)
    p = np.asarray(p, dtype=float)
    l = 0.5
    K11, K12, K21, K22 = 1 + k1 - p * l, -1 + p * l, -1.0, 1.0
    rho0 = M11 * M22 - M12 * M12
    rho1 = M11 * C22 + M22 * C11 - 2 * M12 * C12
    rho2 = M11 * K22 + M22 * K11 - M12 * (K12 + K21) + C11 * C22 - C12 * C12
    rho3 = C11 * K22 + C22 * K11 - C12 * (K12 + K21)
    rho4 = K11 * K22 - K12 * K21
    return np.stack(np.broadcast_arrays(rho0, rho1, rho2, rho3, rho4), -1)


def _affine_rho(xi, c, undamped_rho2=False):
    """rho_0, rho_1, (A2, B2), (A3, B3), rho_4 with rho_2 = A2 + B2 p, rho_3 = A3 + B3 p."""
    r0 = rho_coefficients(xi, c, 0.0)
    r1 = rho_coefficients(xi, c, 1.0)
    if undamped_rho2:
        zero = [0.0] * 4
        u0, u1 = rho_coefficients(xi, zero, 0.0), rho_coefficients(xi, zero, 1.0)
        A2, B2 = u0[..., 2], u1[..., 2] - u0[..., 2]
    else:
        A2, B2 = r0[..., 2], r1[..., 2] - r0[..., 2]
    return r0[..., 0], r0[..., 1], A2, B2, r0[..., 3], r1[..., 3] - r0[..., 3], r0[..., 4]


def _first_positive_root(a, b, c):
    """The smallest positive real root of a p^2 + b p + c (NaN where none), elementwise."""
    a, b, c = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (a, b, c)))
    disc = b * b - 4 * a * c
    sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    with np.errstate(divide="ignore", invalid="ignore"):
        q = -0.5 * (b + np.copysign(sq, b))  # the stable pair of roots q/a and c/q
        r1 = np.where(a != 0, q / a, np.nan)
        r2 = np.where(q != 0, c / q, np.nan)
        linear = np.where((a == 0) & (b != 0), -c / b, np.nan)
    roots = np.stack([r1, r2, linear], -1)
    roots = np.where(roots > 0, roots, np.inf)
    best = roots.min(-1)
    return np.where(np.isfinite(best), best, np.nan)


def _flutter_from_affine(rho0, rho1, A2, B2, A3, B3, rho4):
    # D3 = rho1 rho2 rho3 - rho0 rho3^2 - rho1^2 rho4, with rho2, rho3 affine in p
    a = rho1 * B2 * B3 - rho0 * B3**2
    b = rho1 * (A2 * B3 + B2 * A3) - 2 * rho0 * A3 * B3
    c = rho1 * A2 * A3 - rho0 * A3**2 - rho1**2 * rho4
    return _first_positive_root(a, b, c)


def undamped_loads(xi):
    """(P0, D0): the flutter and divergence reactions without damping (Eq. (70))."""
    rho0, _, A2, B2, _, _, rho4 = _affine_rho(xi, [0.0] * 4)
    root = 2 * np.sqrt(rho0 * rho4)
    return (root - A2) / B2, (-root - A2) / B2


def flutter_load(xi, c):
    """P_d(c, xi): the flutter reaction with damping c = [c~_tL, c~_rL, c~_i, c~_e] (arrays
    broadcast). Falls back to P0 where all damping vanishes."""
    coeffs = _affine_rho(xi, c)
    damped = _flutter_from_affine(*coeffs)
    undamped = undamped_loads(xi)[0]
    return np.where(coeffs[1] > 0, damped, undamped)


def direction(phi1, phi2, phi3):
    """The unit damping direction of Eq. (73): [c_tL, c_rL, c_i, c_e] / r."""
    s1, s2 = np.sin(phi1), np.sin(phi2)
    return [np.cos(phi1), s1 * np.cos(phi2), s1 * s2 * np.cos(phi3), s1 * s2 * np.sin(phi3)]


def ziegler_limit(phi1, phi2, phi3, xi):
    """P_d*(phi, xi) = lim_{r -> 0} P_d(r phi, xi) (Eq. (75))."""
    return _flutter_from_affine(*_affine_rho(xi, direction(phi1, phi2, phi3), undamped_rho2=True))


def divergence_load(xi, c) -> float:
    """D_d for one parameter point: the first real root of the quartic's discriminant (Eq. (66))
    beyond which the characteristic polynomial has a real positive root."""
    rho0, rho1, A2, B2, A3, B3, rho4 = (float(np.asarray(x)) for x in _affine_rho(xi, c))
    P = np.polynomial.Polynomial
    r0, r1, r2, r3, r4 = P([rho0]), P([rho1]), P([A2, B2]), P([A3, B3]), P([rho4])
    disc = (
        27 * (r1**2 * r4 + r0 * r3**2) - 9 * r2 * (8 * r0 * r4 + r1 * r3) + 2 * r2**3
    ) ** 2 - 4 * (r2**2 - 3 * r1 * r3 + 12 * r0 * r4) ** 3
    candidates = sorted(
        r.real for r in disc.roots() if abs(r.imag) <= 1e-9 * max(1.0, abs(r)) and r.real > 0
    )
    for p in candidates:
        for eps in (1e-7, 1e-5):  # just past the root, a pair of positive real eigenvalues
            lam = np.roots([rho0, rho1, A2 + B2 * p * (1 + eps), A3 + B3 * p * (1 + eps), rho4])
            if np.any((np.abs(lam.imag) <= 1e-9 * np.abs(lam)) & (lam.real > 0)):
                return float(p)
    return float("nan")


__all__ = [
    "rho_coefficients",
    "undamped_loads",
    "flutter_load",
    "direction",
    "ziegler_limit",
    "divergence_load",
]
