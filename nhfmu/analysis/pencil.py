"""The quadratic eigenvalue problem T(lambda) x = (lambda^2 M + lambda C + K) x = 0 of a linearized
column, solved so that its small eigenvalues keep their digits for long chains.

Why not only the companion matrix: a first-order form [[0, I], [-M^-1 K, -M^-1 C]] (or its
symmetric scaling L^-1 K L^-T, M = L L^T) has the norm of omega_max^2, the square of the chain's
highest natural frequency (about 6e10 rad^2/s^2 at N = 100 for the defaults: bars of mass 1/N on a
15 kg tip device), and a dense eigensolver is backward stable only relative to that norm. The
flutter pair (|lambda| ~ 0.04 there) then carries an absolute error of 1e-7 (1e-5 for the
unscaled Jacobian of the reduced field): 2.5e-6 relative, measured against a 40-digit Newton
iteration (tests/benchmarks/bench_large_n_analysis.py). The pencil's own coefficients are of
order 1 to 50 near such an eigenvalue, so methods that work on T(lambda) keep it to rounding:

* ``low_eigenvalues``: the eigenvalues of smallest modulus from the reversed pencil
  mu^2 K + mu C + M (mu = 1/lambda), whose companion has the norm ~ 1/omega_min^2 of the low
  end instead: dense for small N, shift-invert Arnoldi (ARPACK, one LU of K) beyond, O(N^2) per
  step. K is nonsingular on the straight column (det(K + pG) = prod k, the paper's Eq. (37)).
* ``refine``: Newton's method on T(lambda) (inverse iteration with a Newton update of lambda),
  which also gives the right and left eigenvectors; ``condition``: the eigenvalue's relative
  condition number (Tisseur 2000), so that a caller can say when a result cannot be trusted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import get_lapack_funcs, lu_solve
from scipy.sparse.linalg import ArpackError, ArpackNoConvergence, LinearOperator, eigs

#: below this size (2N of the companion) the reversed pencil is solved densely
DENSE_SIZE = 64
#: Newton steps at most, and the relative change of lambda that ends the iteration
_NEWTON_STEPS = 12
_NEWTON_RTOL = 8 * np.finfo(float).eps


@dataclass(frozen=True)
class Eigentriplet:
    """An eigenvalue with its right (T x = 0) and left (y^H T = 0) eigenvectors, |x| = |y| = 1."""

    value: complex
    right: np.ndarray
    left: np.ndarray


def _lu_of_maybe_singular(A):
    """The LU factors (lu, piv) of lu_factor, by LAPACK's getrf itself: lu_factor warns of an
    exactly zero pivot (LinAlgWarning), but here a singular A is expected and handled by the
    callers, which look at the pivots (T at a converged eigenvalue, K at the divergence load)."""
    A = np.asarray(A)
    (getrf,) = get_lapack_funcs(("getrf",), (A,))
    lu, piv, info = getrf(A, overwrite_a=False)
    if info < 0:  # an illegal argument: a bug here, not a property of A
        raise ValueError(f"getrf: argument {-info} is illegal")
    return lu, piv


def _singular_lu(A):
    """The LU factors of a (nearly) singular A for inverse iteration: pivots below eps ||A||
    raised to it, so that solves stay finite (the null direction then dominates)."""
    lu, piv = _lu_of_maybe_singular(A)
    floor = np.finfo(float).eps * max(np.linalg.norm(A, 1), np.finfo(float).tiny)
    small = np.flatnonzero(np.abs(np.diag(lu)) < floor)
    lu[small, small] = floor
    return lu, piv


class QuadraticPencil:
    """T(lambda) = lambda^2 M + lambda C + K with N x N real M (positive definite), C, K (complex
    matrices are kept as they are, for the complex step; ``low_eigenvalues`` needs real ones)."""

    def __init__(self, M, C, K):
        self.M, self.C, self.K = (np.asarray(A) for A in (M, C, K))
        self.n = self.M.shape[0]

    def __call__(self, lam) -> np.ndarray:
        return (lam * lam) * self.M + lam * self.C + self.K

    def derivative(self, lam) -> np.ndarray:
        """T'(lambda) = 2 lambda M + C."""
        return (2 * lam) * self.M + self.C

    # --- the low end of the spectrum ---------------------------------------------------------
    def low_eigenvalues(self, count: int) -> np.ndarray:
        """The ``count`` eigenvalues of smallest modulus (all 2N where 2N <= count), accurate
        to rounding relative to each (complex pairs kept whole: one fewer where ``count`` would
        split one). Raises numpy.linalg.LinAlgError where K is singular."""
        n = self.n
        if not np.all(np.isfinite(self.K)):
            raise np.linalg.LinAlgError("K has a non-finite entry")
        lu = _lu_of_maybe_singular(self.K)
        if np.min(np.abs(np.diag(lu[0]))) <= 1e-14 * np.max(np.abs(self.K)):
            raise np.linalg.LinAlgError("K is singular: no reversed pencil")
        if not np.any(self.C):  # lambda^2 = -s: the N x N problem nu = 1/s of K^-1 M
            if n <= max(DENSE_SIZE, count + 2):
                nu = np.linalg.eigvals(lu_solve(lu, self.M))
            else:
                nu = self._arnoldi(
                    lambda v: lu_solve(lu, self.M @ v, check_finite=False), n, count // 2 + 1
                )
            # a real s > 0 gives a pair exactly on the imaginary axis
            root = np.sqrt(-nu.astype(complex))  # mu = 1 / lambda
            mu = np.concatenate([root, -root])
        elif 2 * n <= max(DENSE_SIZE, count + 2):
            B = np.zeros((2 * n, 2 * n))
            B[:n, n:] = np.eye(n)
            B[n:, :n] = -lu_solve(lu, self.M)
            B[n:, n:] = -lu_solve(lu, self.C)
            mu = np.linalg.eigvals(B)
        else:

            def reversed_companion(v):
                top, bottom = v[:n], v[n:]
                rhs = self.M @ top + self.C @ bottom
                return np.concatenate([bottom, -lu_solve(lu, rhs, check_finite=False)])

            mu = self._arnoldi(reversed_companion, 2 * n, count)
        mu = mu[np.argsort(-np.abs(mu))]
        lam = 1.0 / mu[mu != 0]
        if len(lam) > count:
            cut = count
            # a pair is split if the last kept value's conjugate is the next one
            if abs(lam[cut - 1].imag) > 0 and np.isclose(lam[cut], np.conj(lam[cut - 1])):
                cut -= 1
            lam = lam[:cut]
        return lam[np.lexsort((-lam.imag, -lam.real))]

    @staticmethod
    def _arnoldi(apply, size: int, count: int) -> np.ndarray:
        """The ``count`` (+ 2 spare, so that a pair at the edge comes out whole) eigenvalues of
        largest modulus of the operator ``apply`` by ARPACK, to machine precision."""
        op = LinearOperator(
            (size, size), matvec=lambda v: apply(np.asarray(v).ravel()), dtype=float
        )
        k = min(count + 2, size - 2)
        try:
            return eigs(op, k=k, which="LM", tol=0.0, maxiter=100 * k, return_eigenvectors=False)
        except (ArpackNoConvergence, ArpackError) as exc:
            raise np.linalg.LinAlgError(f"ARPACK did not converge: {exc}") from exc

    # --- one eigenvalue to rounding ----------------------------------------------------------
    def refine(self, guess: complex) -> Eigentriplet:
        """The eigenvalue nearest ``guess`` with its eigenvectors, by Newton's method on
        T(lambda) x = 0 with c^H x = 1 (c the first iterate): quadratic convergence for a simple
        eigenvalue, each step one complex LU of T."""
        lam = complex(guess)
        rng = np.random.default_rng(0)  # a fixed start: results do not vary between runs
        x = lu_solve(_singular_lu(self(lam)), rng.standard_normal(self.n) + 0j)
        c = x / np.vdot(x, x)  # c^H x = 1
        previous = math.inf
        for _ in range(_NEWTON_STEPS):
            lu = _singular_lu(self(lam))
            u = lu_solve(lu, self.derivative(lam) @ x)
            step = np.vdot(c, x) / np.vdot(c, u)
            lam -= step
            x = u / np.vdot(c, u)
            # converged, or at the rounding level (the steps no longer shrink quadratically)
            small = abs(step) <= 1e-9 * abs(lam)
            if abs(step) <= _NEWTON_RTOL * abs(lam) or (small and abs(step) > 0.1 * previous):
                break
            previous = abs(step)
        lu = _singular_lu(self(lam))
        x = lu_solve(lu, x)  # one more inverse-iteration step at the final lambda
        y = lu_solve(lu, rng.standard_normal(self.n) + 0j, trans=2)  # T^H y = b: the left vector
        y = lu_solve(lu, y / np.linalg.norm(y), trans=2)
        return Eigentriplet(lam, x / np.linalg.norm(x), y / np.linalg.norm(y))

    def condition(self, triplet: Eigentriplet) -> float:
        """kappa(lambda): relative change of lambda over relative change of M, C, K (each
        perturbed in proportion to its norm; Tisseur, Linear Algebra Appl. 309 (2000)), with
        Frobenius norms."""
        lam, x, y = triplet.value, triplet.right, triplet.left
        a = abs(lam)
        norm = np.linalg.norm  # Frobenius: within sqrt(N) of the 2-norm, without an SVD
        weights = a * a * norm(self.M) + a * norm(self.C) + norm(self.K)
        denominator = a * abs(np.vdot(y, self.derivative(lam) @ x))
        return math.inf if denominator == 0 else float(weights / denominator)

    def solve(self, s: complex, b) -> np.ndarray:
        """T(s)^-1 b."""
        return np.linalg.solve(self(s), b)


__all__ = ["DENSE_SIZE", "Eigentriplet", "QuadraticPencil"]
