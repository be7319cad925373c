"""Linear stability of the column at an equilibrium (Sec. 4 of the paper), for general N.

At an equilibrium q0 with reaction p0 the linearized equations are (Eq. (32))
    M qddot + C qdot + (K + p0 G) q + p w = 0,     w . qdot = 0,
with M, C the inertia and damping matrices at q0, K = d^2V/dq^2, G = da/dq and w = a(q0).
On the hyperplane w . q = 0 (a basis S of it: q = S eta) the reaction drops out of S^T(...) and
the 2N eigenvalues of the pencil (S^T M S, S^T C S, S^T (K + p0 G) S) are those of the bordered
determinant (Eq. (43)) with the trivial non-holonomic zero removed. For beta0 = 0, w = e_X and
S = [I; 0] gives the paper's N x N blocks (Eq. (49)).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cholesky, null_space, solve_triangular
from scipy.optimize import brentq

from ..errors import AnalysisError, BranchEndError, EquilibriumError
from ..physics.model import Column
from ..physics.parameters import Parameters
from ._blas import single_blas_thread
from .equilibria import Equilibrium, equilibrium, with_load
from .pencil import QuadraticPencil

#: the eigenvalues of smallest modulus taken from the pencil itself where the dense companion
#: form loses digits on them (``LinearModel.eigenvalues``)
LOW_COUNT = 16
#: the eigenvalues of smallest modulus that the search for the critical loads of a long chain
#: follows (``critical_loads``)
SEARCH_COUNT = 8
#: the dense eigenvalues stand where eps ||A|| is below this fraction of the smallest of them
DENSE_RTOL = 1e-13
#: from this N on, the critical loads are searched on the SEARCH_COUNT eigenvalues of smallest
#: modulus (shift-invert Arnoldi, O(N^2) a step) and checked on the dense spectrum at the end
LOW_SEARCH_N = 33


def _nearest(dense: np.ndarray, accurate: np.ndarray) -> np.ndarray:
    """For each value of ``accurate``, the index of its nearest entry of ``dense`` (each entry
    taken once)."""
    free = np.ones(len(dense), dtype=bool)
    chosen = []
    for value in accurate:
        candidates = np.flatnonzero(free)
        j = candidates[np.argmin(np.abs(dense[candidates] - value))]
        free[j] = False
        chosen.append(j)
    return np.array(chosen, dtype=int)


@dataclass(frozen=True)
class LinearModel:
    """The matrices of Eq. (32) at an equilibrium, and the reduced (2N-state) companion form."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    G: np.ndarray
    w: np.ndarray
    p: float
    basis: np.ndarray  # S: (N+1) x N, columns span the hyperplane w . q = 0

    def reduced(self):
        """(S^T M S, S^T C S, S^T (K + p G) S)."""
        S = self.basis
        return S.T @ self.M @ S, S.T @ self.C @ S, S.T @ (self.K + self.p * self.G) @ S

    def companion(self) -> np.ndarray:
        """A 2N x 2N state matrix of the reduced system, in the coordinates zeta = L^T eta where
        S^T M S = L L^T (symmetric scaling keeps the small eigenvalues accurate for large N)."""
        Mr, Cr, Kr = self.reduced()
        n = Mr.shape[0]
        L = cholesky(Mr, lower=True)
        Linv = solve_triangular(L, np.eye(n), lower=True)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Linv @ Kr @ Linv.T
        A[n:, n:] = -Linv @ Cr @ Linv.T
        return A

    def pencil(self) -> QuadraticPencil:
        """The reduced quadratic pencil lambda^2 S^T M S + lambda S^T C S + S^T (K + p G) S."""
        return QuadraticPencil(*self.reduced())

    def eigenvalues(self) -> np.ndarray:
        """The 2N non-trivial eigenvalues, sorted by decreasing real part.

        Dense on the companion form (without damping lambda^2 = -s with s the N eigenvalues of
        L^-1 Kr L^-T: half the size, and a stable pair comes out exactly on the imaginary axis),
        whose error is absolute, of the order of eps omega_max^2 (``nhfmu.analysis.pencil``);
        where that is not negligible against the smallest eigenvalues (long chains), the
        ``LOW_COUNT`` of smallest modulus are replaced by their values from the pencil itself,
        accurate to rounding."""
        undamped = not np.any(self.C)
        if undamped:
            Mr, _, Kr = self.reduced()
            n = Mr.shape[0]
            Linv = solve_triangular(cholesky(Mr, lower=True), np.eye(n), lower=True)
            S = Linv @ Kr @ Linv.T
            root = np.sqrt(-np.linalg.eigvals(S).astype(complex))
            lam = np.concatenate([root, -root])
            norm = np.linalg.norm(S, 1)
        else:
            A = self.companion()
            lam = np.linalg.eigvals(A).astype(complex)  # all real: a real array, which the
            norm = np.linalg.norm(A, 1)  # pencil's pairs below would lose their imaginary parts
        smallest = float(np.min(np.abs(lam)))
        if np.finfo(float).eps * norm > DENSE_RTOL * smallest:
            try:
                low = self.pencil().low_eigenvalues(LOW_COUNT)
            except np.linalg.LinAlgError:  # K singular (a fold): the dense values stand
                low = np.empty(0, complex)
            lam[_nearest(lam, low)] = low
        return lam[np.lexsort((-lam.imag, -lam.real))]

    def characteristic_coefficients(self) -> np.ndarray:
        """rho_0 .. rho_2N of det(S^T (M w^2 + C w + K + p G) S) = sum rho_j w^(2N-j) (Eq. (44))."""
        Mr, _, _ = self.reduced()
        return np.linalg.det(Mr) * np.real(np.poly(self.eigenvalues()))


def hurwitz_determinants(rho) -> np.ndarray:
    """D_1 .. D_m of the Hurwitz matrix of rho_0 w^m + ... + rho_m (Eq. (45))."""
    rho = np.asarray(rho, dtype=float)
    m = len(rho) - 1
    H = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            idx = 2 * (i + 1) - (j + 1)
            if 0 <= idx <= m:
                H[i, j] = rho[idx]
    return np.array([np.linalg.det(H[:k, :k]) for k in range(1, m + 1)])


def linear_model(
    params: Parameters,
    eq: Equilibrium | None = None,
    p: float | None = None,
    beta0: float | None = None,
) -> LinearModel:
    """M, C, K, G, w at the equilibrium (default: ``equilibrium(params)``); ``p`` overrides p^QS
    (on the straight column with beta0 = 0 every p is an equilibrium); ``beta0`` overrides the
    parameters' misalignment, with +-pi/2 admitted (``Column``), at a given ``eq``."""
    eq = eq or equilibrium(params)
    column = Column(params, beta0)
    q, N = eq.q, params.N
    w = column.constraint_vector(q)
    if not np.any(w[:N]):
        basis = np.vstack([np.eye(N), np.zeros((1, N))])
    else:
        basis = null_space(w[None, :])
    return LinearModel(
        column.inertia.matrix(q[:N]),
        column.damping.matrix(q[:N]),
        column.stiffness_matrix(),
        column.constraint_gradient(q),
        w,
        eq.p if p is None else float(p),
        basis,
    )


def eigenvalues(params: Parameters, p: float | None = None) -> np.ndarray:
    """The 2N eigenvalues at the case's equilibrium (or, with beta0 = 0, at reaction p)."""
    return linear_model(params, p=p).eigenvalues()


@functools.lru_cache(maxsize=4)
def straight_spectrum(params: Parameters) -> np.ndarray:
    """``eigenvalues(params)`` for beta0 = 0 (the straight column at the case's load), kept for
    the next call with the same parameters (read-only): the flutter load's check in
    ``critical_loads`` and the Hopf point there share one dense eigenvalue problem, the cost that
    matters for long chains (2N = 2000: about 10 s)."""
    if params.beta0 != 0.0:
        raise ValueError("straight_spectrum is for beta0 = 0")
    lam = eigenvalues(params)
    lam.flags.writeable = False
    return lam


# --- critical loads ---------------------------------------------------------------------------
@dataclass(frozen=True)
class CriticalLoads:
    """Critical compressive reactions p^QS (None where none exists below the search limit), with
    the load parameter that produces them (F for dead loading, Delta for spring loading)."""

    flutter: float | None
    divergence: float | None
    flutter_control: float | None = None
    divergence_control: float | None = None
    buckling: float | None = None  # beta0 != 0: the fold of the branch of equilibria (rho_m = 0)
    buckling_control: float | None = None
    #: the load parameter (F or Delta) up to which flutter and divergence were searched, and the
    #: fold (None on the straight column, which has no fold): "none below ..., searched to ..."
    searched_to: float | None = None
    buckling_searched_to: float | None = None
    evaluations: int = 0  # spectra and equilibria the search computed (``MAX_EVALUATIONS``)
    #: the 2N eigenvalues at the fold: one at zero where the fold is a loss of stability (dead
    #: load), none where only the branch at X = 0 ends (the spring's stiffness in X)
    buckling_eigenvalues: tuple[complex, ...] | None = None


def growth_rates(lam):
    """(largest Re of the complex eigenvalues, largest Re of the real ones)."""
    scale = max(1.0, float(np.max(np.abs(lam))))
    is_real = np.abs(lam.imag) <= 1e-7 * np.maximum(np.abs(lam), 1.0)
    cplx = lam.real[~is_real].max() if np.any(~is_real) else -scale
    real = lam.real[is_real].max() if np.any(is_real) else -scale
    return cplx, real


#: the spectra and equilibria one ``critical_loads`` may compute (the N <= 10 grid of
#: tests/analysis/test_search_budget.py needs at most 290): past them it is an
#: ``AnalysisError`` naming the case and the range reached
MAX_EVALUATIONS = 2000
#: the bisections that refine a fold from where the continuation lost the branch
FOLD_BISECTIONS = 40


class _Spectrum:
    """Eigenvalues as a function of one load parameter s (p on the straight column, or F / Delta
    along the equilibrium branch for beta0 != 0), with caching: all 2N of them, or with ``low``
    the SEARCH_COUNT of smallest modulus (``QuadraticPencil.low_eigenvalues``).

    Every spectrum and equilibrium computed counts against ``MAX_EVALUATIONS``; ``progress``
    (if given) is called with (the load's name, s, evaluations) at each. The branch of equilibria
    is continued forward, from the nearest point reached on it below the load, and its end
    (``BranchEndError``), once met, answers every load beyond it at once."""

    def __init__(self, params: Parameters, low: bool = False, progress=None):
        self.params = params
        self.low = low
        self.progress = progress
        self.evaluations = 0
        self.straight = params.beta0 == 0.0
        self.label = "p" if self.straight else ("F" if params.loading == "dead" else "Delta")
        self._lin = linear_model(params) if self.straight else None
        if self.straight:  # the reduced matrices at p = 0 and per unit p: S is constant
            S = self._lin.basis
            self._reduced = [S.T @ A @ S for A in (self._lin.M, self._lin.C, self._lin.K)]
            self._reduced_G = S.T @ self._lin.G @ S
        self._branch: list[tuple[float, np.ndarray]] = []
        self.end: BranchEndError | None = None  # where the branch from the unloaded column ends
        self.damped = bool(np.any(Column(params).damping.matrix(np.zeros(params.N)) != 0.0))
        self.cache: dict[float, np.ndarray] = {}
        self._equilibria: dict[float, Equilibrium] = {}

    def _count(self, s: float) -> None:
        self.evaluations += 1
        if self.evaluations > MAX_EVALUATIONS:
            p = self.params
            reached = max((v for v, _ in self._branch), default=0.0)
            raise AnalysisError(
                f"the search for the critical loads of N = {p.N}, {p.constraint}, {p.loading} "
                f"loading, beta0 = {p.beta0:g} used its {MAX_EVALUATIONS} evaluations at "
                f"{self.label} = {s:.6g}"
                + ("" if self.straight else f" (the branch of equilibria reached {reached:.6g})")
            )
        if self.progress is not None:
            self.progress(self.label, s, self.evaluations)

    def reaction(self, s: float) -> float:
        if self.straight:
            return s
        return self.equilibrium(s).p

    def equilibrium(self, s: float) -> Equilibrium:
        """The equilibrium at load value s, the branch followed from the nearest point reached
        below s (the unloaded column at first); beyond the branch's end, its ``BranchEndError``."""
        if s in self._equilibria:
            return self._equilibria[s]
        if self.end is not None and s >= self.end.beyond:
            raise self.end
        self._count(s)
        params = with_load(self.params, s)
        below = [item for item in self._branch if item[0] <= s]
        try:  # forward in the load only: a continuation that fails going back is no fold
            if below:
                eq = equilibrium(params, steps=4, start=max(below, key=lambda item: item[0]))
            else:
                eq = equilibrium(params)
        except BranchEndError as end:
            self._branch.append((end.reached, end.theta))
            if self.end is None or end.beyond < self.end.beyond:
                self.end = end
            raise
        self._branch.append((s, eq.q[: self.params.N]))
        self._equilibria[s] = eq
        return eq

    def refine_end(self, bisections: int = FOLD_BISECTIONS) -> float:
        """The fold at the branch's end to ~1e-13 relative: bisection on whether an equilibrium
        exists, each one Newton solve from the last one found (the continuation's end stands
        within 1e-9 of its last step, where the critical eigenvalue, ~ sqrt(fold - s), is still
        ~1e-5)."""
        lo, hi, theta = self.end.reached, self.end.beyond, self.end.theta
        for _ in range(bisections):
            if hi - lo <= 1e-13 * abs(hi):
                break
            mid = 0.5 * (lo + hi)
            self._count(mid)
            try:
                eq = equilibrium(with_load(self.params, mid), guess=theta)
            except EquilibriumError:
                hi = mid
                continue
            lo, theta = mid, eq.q[: self.params.N]
            self._equilibria[mid] = eq  # not a start of continuations: it may be past the fold
        return float(lo)

    def linear_model(self, s: float) -> LinearModel:
        if self.straight:
            return dataclasses.replace(self._lin, p=s)
        return linear_model(with_load(self.params, s), self.equilibrium(s))

    def pencil(self, s: float) -> QuadraticPencil:
        if self.straight:
            Mr, Cr, Kr = self._reduced
            return QuadraticPencil(Mr, Cr, Kr + s * self._reduced_G)
        return self.linear_model(s).pencil()

    def all_eigenvalues(self, s: float) -> np.ndarray:
        return self.linear_model(s).eigenvalues()

    def __call__(self, s: float) -> np.ndarray:
        if s not in self.cache:
            self._count(s)
            if self.low:
                try:
                    self.cache[s] = self.pencil(s).low_eigenvalues(SEARCH_COUNT)
                except np.linalg.LinAlgError:  # K singular at s (a fold): the dense spectrum
                    self.cache[s] = self.all_eigenvalues(s)
            else:
                self.cache[s] = self.all_eigenvalues(s)
        return self.cache[s]


def _first_crossing(spectrum: _Spectrum, which: int, grid: np.ndarray, tol: float) -> float | None:
    """The smallest s on ``grid`` where growth[which] exceeds tol, refined by root finding."""
    prev = grid[0]
    for s in grid[1:]:
        try:
            g = growth_rates(spectrum(s))[which]
        except EquilibriumError:
            return None
        if g > tol:
            # with damping the growth rate passes smoothly through 0 (a Hopf crossing, or a real
            # eigenvalue leaving a merged pair): find its root; without damping it jumps from 0 to
            # > 0 (the eigenvalues collide on the axis): find where it exceeds the noise level
            offset = 0.0 if spectrum.damped and growth_rates(spectrum(prev))[which] < 0 else tol
            f = lambda x, offset=offset: growth_rates(spectrum(x))[which] - offset  # noqa: E731
            return brentq(f, prev, s, xtol=1e-13 * max(1.0, abs(s)), rtol=1e-13, maxiter=200)
        prev = s
    return None


@single_blas_thread
def critical_loads(
    params: Parameters,
    load_max: float | None = None,
    scan: int | None = None,
    extend: int = 6,
    divergence: bool = True,
    progress=None,
) -> CriticalLoads:
    """Flutter (a complex pair crossing to Re > 0) and divergence (a real eigenvalue > 0)
    thresholds.

    The load grows from 0 (straight column: the reaction p; beta0 != 0: F or Delta along the branch
    of equilibria). Up to ``load_max`` (default: the first instability bracketed by doubling or
    halving from the scale min(k_i / l_i) / N, then extended interval by interval) the
    load is scanned on ``scan`` steps per interval (default 24 for N <= 10, else 2: the doubling
    bracket alone, for speed), and each first crossing is refined by Brent's method to ~1e-13
    relative. After the first instability the search goes on over ``extend`` doublings.
    A growth rate counts as positive above 1e-10 of the median eigenvalue modulus.
    ``divergence=False`` looks for flutter only.

    From N = LOW_SEARCH_N on, the search follows the SEARCH_COUNT eigenvalues of smallest modulus
    (accurate to rounding, O(N^2) a load) and the dense spectrum at the flutter load confirms
    that no other eigenvalue is unstable there; where one is, the search runs again on the
    dense spectrum.

    Every search is bounded: the brackets by ``BRACKET_DOUBLINGS`` and ``FOLD_DOUBLINGS`` (the
    ranges searched are returned: ``searched_to``, ``buckling_searched_to``), the spectra and
    equilibria computed by ``MAX_EVALUATIONS`` (past it: ``AnalysisError``), each continuation of
    the branch by its Newton solves (``equilibria.BRANCH_SOLVES_MARGIN``). ``progress(name, s,
    count)``, if given, is called at every evaluation (for a progress report: ``analyze``)."""
    if scan is None:
        scan = 24 if params.N <= 10 else 2
    options = dict(load_max=load_max, scan=scan, extend=extend, divergence=divergence)
    spectrum = _Spectrum(params, low=params.N >= LOW_SEARCH_N, progress=progress)
    flutter, diverging, searched = _search(spectrum, **options)
    if spectrum.low and flutter is not None and not _only_pair_unstable(spectrum, flutter):
        spent = spectrum.evaluations
        spectrum = _Spectrum(params, progress=progress)
        spectrum.evaluations = spent  # one budget for both searches
        flutter, diverging, searched = _search(spectrum, **options)
    to_p = spectrum.reaction
    fold, fold_searched = (
        (None, None) if spectrum.straight else _fold(spectrum, _load_scale(params, spectrum))
    )
    at_fold = None if fold is None else tuple(complex(z) for z in spectrum.all_eigenvalues(fold))
    return CriticalLoads(
        None if flutter is None else float(to_p(flutter)),
        None if diverging is None else float(to_p(diverging)),
        None if flutter is None else _control_value(params, flutter, spectrum.straight),
        None if diverging is None else _control_value(params, diverging, spectrum.straight),
        None if fold is None else float(to_p(fold)),
        fold,
        _control_value(params, searched, spectrum.straight),
        fold_searched,
        spectrum.evaluations,
        at_fold,
    )


def _load_scale(params: Parameters, spectrum: _Spectrum) -> float:
    """An Euler-like min(k_i / l_i) / N (N = 2 headline: 1; its flutter load ~ 76), over K where
    the control parameter is Delta."""
    scale = min(k / l for k, l in zip(params.k, params.l, strict=False)) / params.N
    if params.loading == "spring" and not spectrum.straight:
        scale /= params.K
    return scale


def _noise_level(lam: np.ndarray) -> float:
    """The noise level of a growth rate: relative to the typical (median) eigenvalue size, not
    the spectral radius, which overdamped internal modes make huge for long chains."""
    return 1e-10 * max(1.0, float(np.median(np.abs(lam))))


def _only_pair_unstable(spectrum: _Spectrum, flutter: float) -> bool:
    """Whether at the flutter load found on the low spectrum the whole (dense) spectrum has no
    eigenvalue growing beyond the noise level but the critical pair."""
    params = spectrum.params
    if spectrum.straight and params.loading == "dead":  # the Hopf point's spectrum, too
        full = straight_spectrum(params.replace(F=_control_value(params, flutter, True)))
    else:
        full = spectrum.all_eigenvalues(flutter)
    others = np.delete(full, _nearest(full, spectrum(flutter)))
    return not np.any(others.real > _noise_level(full))


#: the doublings (or halvings) from the load scale that may bracket the first instability, and
#: those that may bracket the fold: 2^12 times the Euler-like scale is far beyond every critical
#: load of the default columns (N = 2: flutter at 76 times it)
BRACKET_DOUBLINGS = 30
FOLD_DOUBLINGS = 12


def _search(spectrum: _Spectrum, load_max, scan, extend, divergence):
    """The first flutter and divergence loads (load values s, None where none) of ``spectrum``,
    and the load value up to which they were searched."""
    scale = _load_scale(spectrum.params, spectrum)
    tol = _noise_level(spectrum(0.0))
    wanted = (0, 1) if divergence else (0,)
    found: list[float | None] = [None, None]

    def unstable(s):
        try:
            return max(growth_rates(spectrum(s))) > tol
        except EquilibriumError:
            return True

    if load_max is not None:
        intervals = [(0.0, float(load_max))]
    else:  # bracket the first instability by doubling or halving from the scale
        hi = scale
        if unstable(hi):
            while hi > scale * 2.0**-BRACKET_DOUBLINGS and unstable(hi / 2):
                hi /= 2
        else:
            while hi < scale * 2.0**BRACKET_DOUBLINGS and not unstable(hi):
                hi *= 2
        first = [(hi / 2, hi)] if scan <= 2 else [(0.0, hi)]
        intervals = first + [(hi * 2**j, hi * 2 ** (j + 1)) for j in range(extend)]
    searched = 0.0
    for lo, hi in intervals:
        grid = np.linspace(lo, hi, scan + 1)
        for which in wanted:
            if found[which] is None:
                found[which] = _first_crossing(spectrum, which, grid, tol)
        searched = hi
        if all(found[which] is not None for which in wanted):
            break
        if spectrum.end is not None and spectrum.end.beyond <= hi:
            break  # the branch of equilibria ends: no load beyond it is reached
    if spectrum.end is not None:
        searched = min(searched, spectrum.end.reached)
    return found[0], found[1], searched


def _fold(spectrum: _Spectrum, scale: float, doublings: int = FOLD_DOUBLINGS):
    """Buckling for beta0 != 0: the load where the branch of equilibria followed from the
    unloaded column turns back (a fold, where rho_m = det S^T (K + pG) S vanishes), the last load
    the continuation reaches (to 1e-9 of its last step: ``equilibria._follow_branch``), and the
    load up to which it was searched: (fold, searched to), fold None if the branch goes on to
    ``scale * 2**doublings``. Each load is continued from the last point reached."""
    limit = scale * 2.0**doublings
    hi = scale
    while spectrum.end is None:
        try:
            spectrum.equilibrium(hi)
        except BranchEndError:
            break
        if hi >= limit:
            return None, float(limit)
        hi = min(2.0 * hi, limit)
    end = spectrum.end
    if end.reached > limit:  # met by the flutter search beyond the fold's range
        return None, float(limit)
    fold = spectrum.refine_end()
    return fold, fold


def _control_value(params: Parameters, s: float, straight: bool) -> float:
    """F (dead) or Delta (spring) producing the critical state s."""
    if not straight:
        return float(s)
    if params.loading == "dead":
        return float(s)
    return float(s / params.K)  # p = K (Delta - X^QS) with X^QS = 0


def flutter_load(params: Parameters, **options) -> float | None:
    """The critical compressive reaction for flutter (see ``critical_loads``)."""
    return critical_loads(params, divergence=False, **options).flutter


def det_identity_residual(params: Parameters, p: float, q=None) -> float:
    """|det(KK + p GG) - prod k| / prod k on the N x N blocks (Eq. (37)), at q (default: 0)."""
    column = Column(params)
    q = np.zeros(params.N + 1) if q is None else np.asarray(q, float)
    N = params.N
    block = column.hinge_stiffness + p * column.constraint_gradient(q)[:N, :N]
    target = math.prod(params.k)
    return abs(np.linalg.det(block) - target) / target


__all__ = [
    "LinearModel",
    "linear_model",
    "eigenvalues",
    "hurwitz_determinants",
    "straight_spectrum",
    "CriticalLoads",
    "critical_loads",
    "flutter_load",
    "growth_rates",
    "det_identity_residual",
]
