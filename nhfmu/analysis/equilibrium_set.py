"""Every equilibrium of the column with the block at a prescribed X, with its linear stability
(the non-unique equilibria of the paper's Fig. 7), at any winding of the hinges.

The springs are linear in the angles, so a hinge turned by more than half a turn is a state of its
own (a wound spring), not one of the unwound ones again: no box of one turn holds every
equilibrium.

* violin bow: the X equation gives p = P / cos(beta0) (P = -dXi/dX, the load on the block: F, or
  K (Delta - X)) and the sum of all hinge rows gives k_1 theta_1 = -p (L - X) sin(beta0); rows
  1 .. N-1 then give theta_2 .. theta_N in turn (``equilibria.violin_solution``). The equilibrium
  is unique, however far its hinges are wound.
* skate: let phi = theta_N + beta0 be the direction of the reaction; the X equation reads
  p cos(phi) = P. The hinge rows summed from the tip give every hinge rotation d_i = theta_i -
  theta_{i-1} in turn, k_i d_i = -p sum_{j >= i} l_j sin(phi - theta_j): a shot from the tip to
  the base, which must sit on the block, theta_0 = 0 — one equation h = 0 along the curve
  p cos(phi) = P. The same sums bound every hinge by the reaction, |d_i| <= |p| L_i / k_i with
  L_i = sum_{j >= i} l_j, and so phi: |phi - beta0| = |theta_N| <= |p| sum_i L_i / k_i. Nothing
  bounds the reaction itself: for N = 1 the equations reduce to k theta cos(theta + beta0) =
  -P l sin(beta0), with a root near every zero of the cosine once |theta| > |P| l |sin beta0| / k
  — infinitely many equilibria, wound ever further under an ever larger reaction (and the same
  holds for every N). So the skate's search has a range, stated with its result
  (``SearchRange``): a bound on the reaction or on the hinge rotations, each giving the other
  through the rows above (the last one reads k_N d_N = -p l_N sin(beta0)). By default two ranges
  are searched: every hinge turned by at most half a turn (the unwound configurations: every
  equilibrium Fig. 7 draws), and reactions up to twice the load on the block (a reaction inclined
  by at most 60 degrees to the guide, however wound; none for an unloaded block).

The skate's curve is followed where P != 0 in u = tan(phi - n pi) (windows |cos phi| >= |P| /
max_reaction, between the poles of p; p = +-P sqrt(1 + u^2) moves at most by |P| per unit u, where
in phi it moved by p^2 / |P|), and in p along the lines cos(phi) = 0 where P = 0 (an unloaded
block: the straight column, and wound columns whose reaction is perpendicular to the guide). The
step is adapted so that no sine argument phi - theta_j (nor phi and log p themselves) moves by
more than a turn / ``SAMPLES_PER_TURN`` between samples; each sign change of h is refined by
Brent's method and polished by Newton's method on the full system (the column's own a(q) and G),
which must then hold to rounding. Roots closer together than a step (a pair about to merge at a
fold) can be missed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

from ..errors import EquilibriumError, ParameterError
from ..physics.model import STATIC_BETA0, Column, constraint_is_singular
from ..physics.parameters import Parameters
from .equilibria import Equilibrium, block_load, violin_solution
from .stability import linear_model

#: samples per turn of the fastest sine argument in the skate's scan (``equilibria``)
SAMPLES_PER_TURN = 256
#: the skate's default range: reactions up to this multiple of the load on the block, and (besides)
#: every hinge turned by at most half a turn (the unwound configurations, which Fig. 7 draws)
DEFAULT_REACTION_RATIO = 2.0
DEFAULT_MAX_HINGE_ROTATION = math.pi
#: samples of one scan window before it is refined, and the most it may take
_FIRST_SAMPLES = 65
MAX_SAMPLES = 4_000_000


@dataclass(frozen=True)
class StaticEquilibrium(Equilibrium):
    """An equilibrium with its linear stability: the 2N non-trivial eigenvalues there (None, and
    ``stable`` None, where the constraint leaves Xdot undetermined: a_X = 0)."""

    eigenvalues: np.ndarray | None = None
    stable: bool | None = None

    @property
    def theta(self) -> np.ndarray:
        """The bar rotations."""
        return self.q[:-1]

    @property
    def X(self) -> float:
        """The block position."""
        return float(self.q[-1])

    @property
    def hinge_rotations(self) -> np.ndarray:
        """d_i = theta_i - theta_{i-1} (theta_0 = 0)."""
        return np.diff(np.concatenate([[0.0], self.theta]))

    def as_dict(self) -> dict:
        """The JSON form: theta (list), X, reaction, stable."""
        return {
            "theta": [float(v) for v in self.theta],
            "X": self.X,
            "reaction": float(self.p),
            "stable": self.stable,
        }


@dataclass(frozen=True)
class SearchRange:
    """The range ``equilibria`` searches: every equilibrium with |p| <= ``max_reaction`` and every
    hinge rotation |theta_i - theta_{i-1}| <= ``max_hinge_rotation`` (inf: no bound).
    ``hinge_bounds`` are the bounds the search used hinge by hinge (the skate's, from the
    reaction's bound where that is tighter) and ``phi`` the range of the reaction's direction
    theta_N + beta0 scanned; ``unique``: the equilibrium is unique (violin bow; skate at
    beta0 = 0), nothing is scanned. ``also``: a second range searched besides this one (the
    default's half-turn box), None for one range; ``skipped``: why the default's half-turn box was
    not searched (its hinges wind too fast with the reaction to sample), None if it was."""

    constraint: str
    max_reaction: float
    max_hinge_rotation: float
    hinge_bounds: tuple[float, ...]
    phi: tuple[float, float]
    unique: bool
    also: SearchRange | None = None
    skipped: str | None = None

    @property
    def parts(self) -> tuple[SearchRange, ...]:
        """The ranges searched, each one box of bounds."""
        return (self,) if self.also is None else (self, *self.also.parts)

    def contains(self, e: Equilibrium) -> bool:
        """Whether an equilibrium lies in the range (to rounding)."""
        d = np.abs(np.diff(np.concatenate([[0.0], e.q[:-1]])))
        slack = 1.0 + 1e-12
        inside = abs(e.p) <= self.max_reaction * slack and np.all(
            d <= self.max_hinge_rotation * slack
        )
        return bool(inside or (self.also is not None and self.also.contains(e)))

    def describe(self) -> str:
        """The range in words, as ``nhfmu equilibria`` prints it."""
        if self.skipped is not None:
            return f"{replace(self, skipped=None).describe()}; not searched: {self.skipped}"
        if self.also is not None:
            first = replace(self, also=None).describe()
            second = self.also.describe().removeprefix("every equilibrium ")
            return f"{first}; and every one {second}"
        limits = []
        if math.isfinite(self.max_reaction):
            limits.append(f"reaction |p| <= {self.max_reaction:.6g}")
        if math.isfinite(self.max_hinge_rotation):
            rotation = _angle(self.max_hinge_rotation)
            limits.append(f"every hinge rotation |theta_i - theta_i-1| <= {rotation}")
        if self.unique:
            what = "the unique equilibrium" + (" at any winding" if not limits else "")
            return what + (f", kept if {' and '.join(limits)}" if limits else "")
        bounds = ", ".join(f"{b:.4g}" for b in self.hinge_bounds)
        return (
            f"every equilibrium with {' and '.join(limits)} (so hinge rotations up to "
            f"[{bounds}] rad, theta_N + beta0 in [{self.phi[0]:.6g}, {self.phi[1]:.6g}])"
        )

    def as_dict(self) -> dict:
        """The JSON form (inf as None)."""

        def finite(v):
            return float(v) if math.isfinite(v) else None

        return {
            "max_reaction": finite(self.max_reaction),
            "max_hinge_rotation": finite(self.max_hinge_rotation),
            "hinge_bounds": [finite(b) for b in self.hinge_bounds],
            "phi": [float(v) for v in self.phi],
            "unique": self.unique,
            "also": None if self.also is None else self.also.as_dict(),
            "skipped": self.skipped,
        }


def _angle(value: float) -> str:
    return "pi" if value == math.pi else f"{value:.6g} rad"


def _bound(name: str, value) -> float:
    if value is None:
        return math.inf
    value = float(value)
    if not value > 0:  # NaN too
        raise ParameterError(name, value, "a number > 0 (or inf: no bound)")
    return value


def search_range(
    params: Parameters,
    X: float = 0.0,
    beta0: float | None = None,
    max_reaction: float | None = None,
    max_hinge_rotation: float | None = None,
) -> SearchRange:
    """The range ``equilibria`` searches for these arguments (see there and the module's
    docstring)."""
    beta0 = params.beta0 if beta0 is None else STATIC_BETA0.check(beta0)
    p_max = _bound("max_reaction", max_reaction)
    d_max = _bound("max_hinge_rotation", max_hinge_rotation)
    N = params.N
    if params.constraint == "violin" or beta0 == 0.0:
        return SearchRange(params.constraint, p_max, d_max, (d_max,) * N, (beta0, beta0), True)
    if max_reaction is None and max_hinge_rotation is None:
        half_turn = _box(params, beta0, math.inf, DEFAULT_MAX_HINGE_ROTATION)
        P = block_load(params, X)
        if P == 0.0:  # an unloaded block sets no scale for the reaction
            return half_turn
        loaded = _box(params, beta0, DEFAULT_REACTION_RATIO * abs(P), math.inf)
        if _samples_needed(params, beta0, P, half_turn) > MAX_SAMPLES / 4:
            return replace(
                loaded,
                skipped="every hinge within half a turn (its hinges wind too fast with the "
                "reaction to sample; give --max-hinge-rotation or --max-reaction to try a range)",
            )
        return replace(loaded, also=half_turn)
    return _box(params, beta0, p_max, d_max)


def _box(params: Parameters, beta0: float, p_max: float, d_max: float) -> SearchRange:
    """The skate's range of the bounds |p| <= p_max, every |d_i| <= d_max."""
    k, l = np.asarray(params.k), np.asarray(params.l)
    # the last hinge's row, k_N d_N = -p l_N sin(beta0): a hinge bound bounds the reaction
    p_max = min(p_max, k[-1] * d_max / (l[-1] * abs(math.sin(beta0))))
    reach = np.cumsum(l[::-1])[::-1]  # L_i = sum_{j >= i} l_j
    hinges = tuple(float(min(d_max, p_max * L / ki)) for L, ki in zip(reach, k, strict=True))
    span = sum(hinges)
    return SearchRange(params.constraint, p_max, d_max, hinges, (beta0 - span, beta0 + span), False)


def _samples_needed(params: Parameters, beta0: float, P: float, rng: SearchRange) -> float:
    """An estimate of the most samples one window of ``rng`` needs at ``SAMPLES_PER_TURN`` (the
    rates on a grid of 257 points; the scan refines where they are fast)."""
    step, most = 2 * math.pi / SAMPLES_PER_TURN, 0.0
    for s0, s1, point in _curves(P, rng):
        s = np.linspace(s0, s1, 257)
        phi, p, dphi, dp, own = point(s)
        _, _, rate = _skate_shot(params, beta0, phi, p, dphi, dp)
        rate = np.maximum(rate, own)
        need = np.sum(np.ceil(np.maximum(rate[:-1], rate[1:]) * np.diff(s) / step))
        most = max(most, float(need) if np.isfinite(need) else math.inf)
    return most


def _skate_shot(params: Parameters, beta0: float, phi, p, dphi, dp):
    """Shooting from the tip for the skate at reaction directions phi and reactions p (arrays, or
    scalars), moving with ds along the scanned curve at rates dphi, dp: the hinge rotations d
    (N x n, d[i] of hinge i + 1), theta_0 (zero at an equilibrium) and the fastest rate of the
    sine arguments phi - theta_j."""
    k, l = np.asarray(params.k), np.asarray(params.l)
    phi, p = np.broadcast_arrays(np.asarray(phi, float), np.asarray(p, float))
    d = np.empty((params.N, *phi.shape))
    theta, dtheta = phi - beta0, dphi + 0.0 * phi  # theta_N and its rate
    following = dfollowing = 0.0  # k_{i+1} d_{i+1} and its rate, zero beyond the tip
    rate = np.zeros_like(phi)
    for i in range(params.N - 1, -1, -1):
        arg, darg = phi - theta, dphi - dtheta
        rate = np.maximum(rate, np.abs(darg))
        s = np.sin(arg)
        d[i] = (following - p * l[i] * s) / k[i]
        dd = (dfollowing - dp * l[i] * s - p * l[i] * np.cos(arg) * darg) / k[i]
        following, dfollowing = k[i] * d[i], k[i] * dd
        theta, dtheta = theta - d[i], dtheta - dd  # theta_{i-1}
    return d, theta, rate


def _curves(P: float, rng: SearchRange):
    """The pieces of the curve p cos(phi) = P in the range, each as (s0, s1, point): point(s)
    gives phi, p, their rates dphi/ds, dp/ds and the rate of phi and log p themselves."""
    lo, hi = rng.phi
    p_max = rng.max_reaction
    pieces = []
    if P != 0.0:  # between the poles of p, along u = tan(phi - n pi)
        if p_max < abs(P):
            return pieces
        half = math.acos(abs(P) / p_max)  # |cos phi| >= |P| / p_max around every multiple of pi

        def along_u(n):
            # p = P / cos(phi) = (-1)^n P sqrt(1 + u^2): dp/du is bounded by |P| (in phi it grows
            # as p^2 / P towards the poles, and so did the samples a scan in phi needs)
            sign = -1.0 if n % 2 else 1.0

            def point(u):
                root = np.sqrt(1.0 + u * u)
                p = sign * P * root
                own = np.maximum(1.0, np.abs(u)) / (1.0 + u * u)  # of phi and log p
                return n * math.pi + np.arctan(u), p, 1.0 / (1.0 + u * u), sign * P * u / root, own

            return point

        for n in range(math.ceil((lo - half) / math.pi), math.floor((hi + half) / math.pi) + 1):
            a, b = max(lo, n * math.pi - half), min(hi, n * math.pi + half)
            if a < b:
                pieces.append((math.tan(a - n * math.pi), math.tan(b - n * math.pi), along_u(n)))
    elif p_max > 0.0:  # along p on the lines cos(phi) = 0

        def along_p(phi):
            return lambda s: (phi, s, 0.0, 1.0, 0.0)

        first = math.ceil((lo - math.pi / 2) / math.pi)
        for n in range(first, math.floor((hi - math.pi / 2) / math.pi) + 1):
            pieces.append((-p_max, p_max, along_p(math.pi / 2 + n * math.pi)))
    return pieces


def _interior(s: np.ndarray, pieces: np.ndarray) -> np.ndarray:
    """The points that cut interval j of the samples s into pieces[j] equal parts."""
    cuts = np.maximum(pieces - 1, 0)
    starts = np.repeat(s[:-1], cuts)
    widths = np.repeat(np.diff(s) / np.maximum(pieces, 1), cuts)
    first = np.repeat(np.cumsum(cuts) - cuts, cuts)
    return starts + (np.arange(len(starts)) - first + 1) * widths


def _resolved_scan(scan, s0: float, s1: float, step: float):
    """Samples s of [s0, s1] and scan(s) = (h, rate) there, refined until no rate carries a sine
    argument further than ``step`` between neighbours."""
    s = np.linspace(s0, s1, _FIRST_SAMPLES)
    h, rate = scan(s)
    while True:  # refine only the intervals crossed too fast
        pieces = np.ceil(np.maximum(rate[:-1], rate[1:]) * np.diff(s) / step)
        if pieces.max() <= 1:
            return s, h
        if not len(s) + np.sum(pieces - 1) <= MAX_SAMPLES:  # a NaN rate too
            raise EquilibriumError(
                f"the range searched needs more than {MAX_SAMPLES:.0e} samples of the reaction's "
                "direction in one window (the hinges wind too fast with the load there): narrow "
                "it with max_reaction or max_hinge_rotation"
            )
        new = _interior(s, pieces.astype(int))
        h_new, rate_new = scan(new)
        order = np.argsort(np.concatenate([s, new]), kind="stable")
        s = np.concatenate([s, new])[order]
        h, rate = np.concatenate([h, h_new])[order], np.concatenate([rate, rate_new])[order]


def _skate_roots(params: Parameters, beta0: float, P: float, rng: SearchRange, samples: int):
    """(theta, p) at every root of theta_0 along the curve p cos(phi) = P in the range."""
    found = []
    for s0, s1, point in _curves(P, rng):

        def scan(s, point=point):
            phi, p, dphi, dp, own = point(s)
            _, theta_0, rate = _skate_shot(params, beta0, phi, p, dphi, dp)
            return theta_0, np.maximum(rate, own)

        s, h = _resolved_scan(scan, s0, s1, 2 * math.pi / samples)
        change = np.nonzero(np.sign(h[:-1]) * np.sign(h[1:]) < 0)[0]
        roots = list(s[h == 0.0]) + [
            brentq(lambda x, scan=scan: float(scan(x)[0]), s[j], s[j + 1], xtol=1e-15, rtol=1e-15)
            for j in change
        ]
        for x in roots:
            phi, p, dphi, dp, _ = point(x)
            d, _, _ = _skate_shot(params, beta0, phi, p, dphi, dp)
            found.append((np.cumsum(d), float(p)))
    return found


def _polish(column: Column, theta, p, X, iterations: int = 3):
    """Newton's method on the full system grad V + p a = 0 in (theta, p) (the column's own a(q),
    G = da/dq); returns (q, p, relative residual)."""
    N = column.N
    z = np.append(theta, p)
    scale = max(max(column.params.k), abs(block_load(column.params, X)), 1e-300)

    def residual(z):
        q = np.append(z[:N], X)
        return column.potential_gradient(q) + z[N] * column.constraint_vector(q), q

    for _ in range(iterations):
        r, q = residual(z)
        a, G = column.constraint_vector(q), column.constraint_gradient(q)
        J = np.empty((N + 1, N + 1))
        J[:N, :N] = column.hinge_stiffness + z[N] * G[:N, :N]
        J[N, :N] = z[N] * G[N, :N]
        J[:, N] = a
        try:
            z = z - np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            break
    r, q = residual(z)
    return q, float(z[N]), float(np.max(np.abs(r)) / (scale * (1.0 + abs(z[N]))))


def equilibria(
    params: Parameters,
    X: float = 0.0,
    beta0: float | None = None,
    max_reaction: float | None = None,
    max_hinge_rotation: float | None = None,
    samples_per_turn: int = SAMPLES_PER_TURN,
) -> list[StaticEquilibrium]:
    """Every equilibrium with the block at X in the range of ``search_range`` (the reaction
    |p| <= ``max_reaction``, every hinge rotation |theta_i - theta_{i-1}| <=
    ``max_hinge_rotation``), sorted by elastic energy, each with its stability (see the module's
    docstring for the method).

    The violin bow's equilibrium is unique and returned at any winding unless a bound given
    excludes it. The skate's are infinitely many (ever more wound): with neither bound given,
    those with every hinge rotation <= ``DEFAULT_MAX_HINGE_ROTATION`` (half a turn) and those with
    |p| <= ``DEFAULT_REACTION_RATIO`` |P| are searched (P the load on the block).

    ``beta0`` (default ``params.beta0``) may be +-pi/2 here (a static problem): for the skate the
    equilibria then have a_X = -sin(theta_N) != 0 under load, and their stability is defined; for
    the violin bow a_X = cos(beta0) vanishes identically (no equilibrium can carry a load, and the
    dynamics are singular everywhere), so |beta0| < pi/2 is required there."""
    beta0 = params.beta0 if beta0 is None else STATIC_BETA0.check(beta0)
    X = float(X)
    if not math.isfinite(X):
        raise ParameterError("X", X, "a finite number")
    rng = search_range(params, X, beta0, max_reaction, max_hinge_rotation)
    column = Column(params, beta0)
    P = block_load(params, X)
    if params.constraint == "violin":
        if math.cos(beta0) < 1e-12:
            raise ParameterError(
                "beta0", beta0, "|beta0| < pi/2 for the violin bow (a_X = cos beta0 vanishes)"
            )
        candidates = [violin_solution(params, beta0, P, X)]
    elif beta0 == 0.0 or P == 0.0:  # the straight column (unique at beta0 = 0)
        candidates = [(np.zeros(params.N), P)]
    else:
        candidates = []
    if not rng.unique:
        for part in rng.parts:
            candidates += _skate_roots(params, beta0, P, part, int(samples_per_turn))
    found: list[StaticEquilibrium] = []
    for theta, p in candidates:
        q, p, res = _polish(column, theta, p, X)
        if res > 1e-10 or not rng.contains(Equilibrium(q, p)):
            continue  # a sign change of h at a jump, not a root; or outside the range
        if any(np.max(np.abs(q - e.q)) < 1e-8 for e in found):
            continue
        eq = Equilibrium(q, p)
        lam = stable = None
        if not constraint_is_singular(column.constraint_vector(q)):
            lam = linear_model(params, eq, beta0=beta0).eigenvalues()
            stable = bool(np.max(lam.real) <= 1e-10 * max(1.0, float(np.max(np.abs(lam)))))
        found.append(StaticEquilibrium(q, p, lam, stable))
    K = column.hinge_stiffness

    def order(e):  # energies equal to 10 digits (mirror pairs): the larger reaction first
        return float(f"{float(e.theta @ K @ e.theta):.10g}"), -e.p

    return sorted(found, key=order)


__all__ = [
    "DEFAULT_MAX_HINGE_ROTATION",
    "DEFAULT_REACTION_RATIO",
    "SAMPLES_PER_TURN",
    "SearchRange",
    "StaticEquilibrium",
    "equilibria",
    "search_range",
]
