"""Analysis and control design on the exported state space, with python-control.

Pure functions: parameters in, results out. (The FMU in a loop closed by these designs is
``nhfmu.fmu.hosting.experiments.cosimulate``; the figures are drawn by ``nhfmu.scenarios``.)

* ``pole_paths``: the poles of ``nhfmu.linear.statespace.linearize`` as the load grows (a root
  locus in the load); ``load_crossings`` finds where they cross into the right half-plane
  (flutter: a complex pair; divergence: a real pole), to be compared with
  ``nhfmu.analysis.stability.critical_loads``.
* ``modal_table``: natural frequencies and damping ratios (``control.damp``).
* ``pair_controllability``: controllability and observability of every input/output pair, by
  the rank of the Kalman matrices and by the modal (PBH) measures |w_k^H b| and |c v_k|.
* ``lqr_design``: an LQR state feedback through one input or several (default the base hinge
  torque ``torque[1]``) that stabilizes the straight column beyond the flutter load;
  ``LQRDesign.poles_at`` gives its closed-loop poles on another case (the load it is run at).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from ..analysis.equilibria import with_load
from ..analysis.stability import flutter_load, growth_rates
from ..errors import ControlDesignError, LinearizationError
from ..physics.parameters import Parameters, default_parameters
from .statespace import linearization


def nontrivial_poles(sys, keep_X: bool) -> np.ndarray:
    """The poles of ``sys`` without the trivial non-holonomic zero (present when X is a state)."""
    lam = np.asarray(sys.poles(), dtype=complex)
    if keep_X:
        lam = np.delete(lam, int(np.argmin(np.abs(lam))))
    return lam[np.lexsort((-lam.imag, -lam.real))]


def poles_at(params: Parameters, load: float | None = None) -> tuple[float, np.ndarray]:
    """(reaction p0, the 2N poles) of the linearized column at load F (dead) or Delta (spring)."""
    if load is not None:
        params = with_load(params, load)
    lin = linearization(params)
    return lin.equilibrium.p, nontrivial_poles(lin.statespace(), lin.keep_X)


@dataclass(frozen=True)
class PolePaths:
    """Poles against the load: ``poles[k, j]`` is pole j at ``loads[k]`` (paths kept continuous),
    ``reactions[k]`` the compressive reaction p0 there."""

    params: Parameters
    loads: np.ndarray
    reactions: np.ndarray
    poles: np.ndarray


def pole_paths(params: Parameters, loads) -> PolePaths:
    """A root locus in the load: the poles for each load value (F or Delta), matched from one load
    to the next (least total distance), so that each column of ``poles`` is one path."""
    loads = np.asarray(loads, dtype=float)
    reactions, rows = [], []
    for value in loads:
        p0, lam = poles_at(params, value)
        if rows:
            prev = rows[-1]
            cost = np.abs(prev[:, None] - lam[None, :])
            _, order = linear_sum_assignment(cost)
            lam = lam[order]
        reactions.append(p0)
        rows.append(lam)
    return PolePaths(params, loads, np.array(reactions), np.array(rows))


@dataclass(frozen=True)
class Crossings:
    """Loads (F or Delta) and reactions p0 where the poles of the exported system first cross:
    flutter (a complex pair to Re > 0) and divergence (a real pole > 0); None if not found."""

    flutter_load: float | None
    flutter_p: float | None
    divergence_load: float | None
    divergence_p: float | None


def load_crossings(
    params: Parameters, load_max: float, scan: int = 200, tol: float = 1e-10
) -> Crossings:
    """Scan the load from 0 to ``load_max`` on ``scan`` steps and refine each first crossing of
    the exported system's poles (python-control ``poles()``) by Brent's method.

    A growth rate counts as positive above ``tol`` times the spectral radius at zero load: above
    the rounding noise of purely imaginary poles in the undamped case (~1e-12 here), which would
    otherwise trip the test before the eigenvalues really collide."""
    found: list[float | None] = [None, None]
    tol = tol * max(1.0, float(np.max(np.abs(poles_at(params, 0.0)[1]))))

    def g(which, s):
        return growth_rates(poles_at(params, s)[1])[which] - tol

    grid = np.linspace(0.0, float(load_max), scan + 1)
    values = [growth_rates(poles_at(params, s)[1]) for s in grid]
    for which in (0, 1):
        for k in range(1, len(grid)):
            if values[k][which] > tol and values[k - 1][which] <= tol:
                found[which] = brentq(
                    lambda s, which=which: g(which, s),
                    grid[k - 1],
                    grid[k],
                    xtol=1e-13 * max(1.0, grid[k]),
                    rtol=1e-14,
                    maxiter=200,
                )
                break
    reaction = lambda s: None if s is None else float(poles_at(params, s)[0])  # noqa: E731
    return Crossings(found[0], reaction(found[0]), found[1], reaction(found[1]))


@dataclass(frozen=True)
class Mode:
    """One pole of a state space with its natural frequency |lambda| and damping ratio."""

    pole: complex
    natural_frequency: float  # |lambda|
    damping_ratio: float  # -Re(lambda) / |lambda|


def modal_table(sys) -> list[Mode]:
    """Natural frequencies and damping ratios of the poles (``control.damp``), one entry a pole."""
    import control

    wn, zeta, poles = control.damp(sys, doprint=False)
    return [Mode(complex(p), float(w), float(z)) for w, z, p in zip(wn, zeta, poles, strict=False)]


@dataclass(frozen=True)
class PairTest:
    """Controllability of one input and observability of one output (and their pair)."""

    input: str
    output: str
    ctrb_rank: int
    obsv_rank: int
    n: int  # the number of non-trivial modes (the states, less the trivial zero when X is a state)
    min_modal_controllability: float  # min_k |w_k^H b| / (|w_k| |b|) (0: an uncontrollable mode)
    min_modal_observability: float  # min_k |c v_k| / (|c| |v_k|)
    uncontrollable_poles: tuple = field(default=())
    unobservable_poles: tuple = field(default=())

    @property
    def controllable(self) -> bool:
        """Whether the input reaches every non-trivial mode."""
        return self.ctrb_rank >= self.n and not self.uncontrollable_poles

    @property
    def observable(self) -> bool:
        """Whether the output sees every non-trivial mode."""
        return self.obsv_rank >= self.n and not self.unobservable_poles


def _rank(M: np.ndarray, tol: float) -> int:
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > tol * s[0])) if s.size and s[0] > 0 else 0


def pair_controllability(
    sys, tol: float = 1e-9, keep_X: bool | None = None
) -> dict[tuple[str, str], PairTest]:
    """For every (input, output): the ranks of ctrb(A, b) and obsv(A, c), and the modal measures.

    A mode counts as uncontrollable (unobservable) when its normalized modal measure is below
    ``tol``. With X a state, the trivial zero pole is excluded from the modal test and the rank
    counted against n - 1 when it is structurally unreachable. The rank uses a relative SVD
    threshold of ``tol`` on the column-scaled Kalman matrices."""
    import control

    A, B, C = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C))
    n = A.shape[0]
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V).conj().T  # left eigenvectors: W[:, k]^H A = lam_k W[:, k]^H
    if keep_X is None:
        keep_X = "X" in list(sys.state_labels)
    skip = {int(np.argmin(np.abs(lam)))} if keep_X else set()
    out = {}
    for j, uname in enumerate(sys.input_labels):
        b = B[:, j]
        ctrb = np.asarray(control.ctrb(A, b[:, None]))
        ctrb = ctrb / np.maximum(np.linalg.norm(ctrb, axis=0), 1e-300)
        cr = _rank(ctrb, tol) if np.any(b) else 0
        nb = np.linalg.norm(b)
        mc = [
            abs(W[:, k].conj() @ b) / (np.linalg.norm(W[:, k]) * nb) if nb > 0 else 0.0
            for k in range(n)
        ]
        for i, yname in enumerate(sys.output_labels):
            c = C[i]
            obsv = np.asarray(control.obsv(A, c[None, :]))
            obsv = obsv / np.maximum(np.linalg.norm(obsv, axis=1), 1e-300)[:, None]
            orank = _rank(obsv, tol) if np.any(c) else 0
            nc = np.linalg.norm(c)
            mo = [
                abs(c @ V[:, k]) / (nc * np.linalg.norm(V[:, k])) if nc > 0 else 0.0
                for k in range(n)
            ]
            keep = [k for k in range(n) if k not in skip]
            out[(uname, yname)] = PairTest(
                uname,
                yname,
                cr,
                orank,
                n - len(skip) if skip else n,
                float(min(mc[k] for k in keep)),
                float(min(mo[k] for k in keep)),
                tuple(complex(lam[k]) for k in keep if mc[k] < tol),
                tuple(complex(lam[k]) for k in keep if mo[k] < tol),
            )
    return out


# --- LQR: flutter suppression -------------------------------------------------------------------
def _sort_poles(lam: np.ndarray) -> np.ndarray:
    return lam[np.lexsort((-lam.imag, -lam.real))]


@dataclass(frozen=True)
class LQRDesign:
    """u = -K x through ``inputs`` on the exported states; poles open and closed."""

    params: Parameters
    inputs: tuple[str, ...]
    states: list[str]
    K: np.ndarray  # len(inputs) x nx
    S: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    alpha: float
    open_poles: np.ndarray
    closed_poles: np.ndarray
    sys: object  # the open-loop StateSpace

    @property
    def input(self) -> str:
        """The input of a single-input design."""
        if len(self.inputs) != 1:
            raise ValueError(f"the design has {len(self.inputs)} inputs: {', '.join(self.inputs)}")
        return self.inputs[0]

    @property
    def gains(self) -> dict[str, float]:
        """The gain on each state of a single-input design, {state name: K entry}."""
        self.input  # noqa: B018 (refuses a multi-input design)
        return dict(zip(self.states, self.K.ravel().tolist(), strict=True))

    def _input_matrix(self, sys) -> np.ndarray:
        labels = list(sys.input_labels)
        return np.asarray(sys.B, float)[:, [labels.index(u) for u in self.inputs]]

    def closed_loop(self):
        """The closed-loop StateSpace (the inputs now add to u = -K x)."""
        import control

        labels = list(self.sys.input_labels)
        A, B, C, D = (
            np.asarray(m, float) for m in (self.sys.A, self.sys.B, self.sys.C, self.sys.D)
        )
        Kfull = np.zeros((B.shape[1], A.shape[0]))
        for row, u in enumerate(self.inputs):
            Kfull[labels.index(u)] = self.K[row]
        return control.ss(
            A - B @ Kfull,
            B,
            C - D @ Kfull,
            D,
            inputs=labels,
            outputs=list(self.sys.output_labels),
            states=list(self.sys.state_labels),
            name=f"{self.sys.name}_lqr",
        )

    def poles_at(self, params: Parameters) -> np.ndarray:
        """The closed-loop poles of this gain on the column of ``params`` (another load, another
        damping: the case the controller is run at), linearized at that case's equilibrium with
        the design's states; the trivial non-holonomic zero (X a state) is left out."""
        lin = linearization(params, keep_X="X" in self.states)
        sys = lin.statespace()
        if list(sys.state_labels) != self.states:
            raise LinearizationError(
                f"the case has the states {list(sys.state_labels)}, the design {self.states}"
            )
        A = np.asarray(sys.A, float)
        lam = np.linalg.eigvals(A - self._input_matrix(sys) @ self.K).astype(complex)
        if lin.keep_X:
            lam = np.delete(lam, int(np.argmin(np.abs(lam))))
        return _sort_poles(lam)

    def sampled_poles(self, h: float, delay_steps: int = 0) -> np.ndarray:
        """The closed-loop poles with the feedback sampled every h and held (ZOH), as continuous
        rates log(z) / h: what an FMU loop with communication step h realizes. ``delay_steps`` = 1
        is a loop that applies over [t_k, t_k + h] the input computed from the state at t_k - h
        (a Jacobi master, fmpy's SSP master: the controller's output reaches the column one step
        late); it adds len(inputs) poles of the delay."""
        from scipy.linalg import expm

        A = np.asarray(self.sys.A, float)
        B = self._input_matrix(self.sys)
        n, m = B.shape
        E = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * h)
        Ad, Bd = E[:n, :n], E[:n, n:]
        if delay_steps == 0:
            step = Ad - Bd @ self.K
        elif delay_steps == 1:  # [x_{k+1}; u_{k+1}] = [Ad Bd; -K 0] [x_k; u_k]
            step = np.block([[Ad, Bd], [-self.K, np.zeros((m, m))]])
        else:
            raise ValueError(f"delay_steps = {delay_steps}: allowed 0 or 1")
        z = np.linalg.eigvals(step).astype(complex)
        z = z[np.abs(z) > 1e-300]  # a pole at z = 0 (the delay's, with K of rank < m) has no rate
        return _sort_poles(np.log(z) / h)


def _poles_text(poles) -> str:
    return ", ".join(
        f"{p.real:.6g}" + (f" +- {p.imag:.6g}j" if p.imag else "") for p in poles if p.imag >= 0
    )


def _load_text(params: Parameters) -> str:
    if params.loading == "spring":
        return f"Delta = {params.Delta:.6g} m (K = {params.K:g} N/m)"
    critical = flutter_load(params)
    ratio = f" ({params.F / critical:.4g} x the flutter load)" if critical else ""
    return f"F = {params.F:.6g} N{ratio}"


def design_report(design: LQRDesign, run: Parameters | None = None) -> tuple[str, bool]:
    """(the design in a few lines, whether it stabilizes the column of ``run``: the case the loop
    is run at, default the design's): the closed-loop poles at the design load and, for another
    run case, at that one (a complex pair printed once, as a +- b j)."""
    run = design.params if run is None else run
    lines = [
        f"LQR through {', '.join(design.inputs)} on {', '.join(design.states)} at "
        f"{_load_text(design.params)}, alpha = {design.alpha:g}",
        *(
            f"K[{u}] = [{', '.join(f'{k:.6g}' for k in row)}]"
            for u, row in zip(design.inputs, design.K, strict=True)
        ),
        f"closed-loop poles at the design load: {_poles_text(design.closed_poles)}",
    ]
    poles = design.poles_at(run)
    stable = bool(np.all(poles.real < 0))
    if run != design.params:
        lines.append(f"run at {_load_text(run)}: closed-loop poles {_poles_text(poles)}")
    lines.append(
        "the controller stabilises the column there"
        if stable
        else "the controller does NOT stabilise the column at the load it is run at"
    )
    return "\n".join(lines), stable


def lqr_design(
    params: Parameters | None = None,
    load_factor: float | None = 1.5,
    input: str | Sequence[str] = "torque[1]",
    Q=None,
    R=1.0,
    alpha: float = 0.0,
) -> LQRDesign:
    """LQR state feedback (python-control ``lqr``) through ``input`` (one input name or several)
    on the exported state space.

    Default case: the headline column (skate, c_i = 1.5) at F = ``load_factor`` x F_cr (F_cr its
    flutter load); ``load_factor=None`` keeps the load of ``params``. Q defaults to the identity on
    the states, R = 1 (a number: R times the identity on the inputs). ``alpha`` > 0 designs on
    A + alpha I (a prescribed degree of stability: every closed-loop pole then has Re < -alpha).
    A bad name, weight or load, or a pair (A, B) the Riccati equation cannot stabilize, raises
    ``ControlDesignError`` naming it."""
    import control

    params = default_parameters() if params is None else params
    if load_factor is not None:
        if not (np.isfinite(load_factor) and load_factor > 0):
            raise ControlDesignError(
                f"load factor = {load_factor!r} is invalid: allowed a finite number > 0"
            )
        critical = flutter_load(params)
        if critical is None:
            raise ControlDesignError(
                "load factor: the case has no flutter load to scale; give its load instead "
                "(--set F=... on the command line, load_factor=None with F in Python)"
            )
        params = with_load(params, load_factor * critical)
    lin = linearization(params)
    sys = lin.statespace()
    labels = list(sys.input_labels)
    inputs = (input,) if isinstance(input, str) else tuple(input)
    for u in inputs:
        if u not in labels:
            raise ControlDesignError(
                f"input {u!r} is not an input of the column: allowed {', '.join(labels)}"
            )
    if not inputs or len(set(inputs)) != len(inputs):
        raise ControlDesignError(f"inputs {list(inputs)}: allowed distinct names of {labels}")
    if not (np.isfinite(alpha) and alpha >= 0):
        raise ControlDesignError(f"alpha = {alpha!r} is invalid: allowed a finite number >= 0")
    A = np.asarray(sys.A, float)
    B = np.asarray(sys.B, float)[:, [labels.index(u) for u in inputs]]
    n, m = B.shape
    Q = np.eye(n) if Q is None else np.asarray(Q, float)
    R = np.asarray(R, float) * (np.eye(m) if np.ndim(R) == 0 else 1.0)
    R = np.diag(R) if R.ndim == 1 else R
    for name, W, size, strict in (("Q", Q, n, False), ("R", R, m, True)):
        if W.shape != (size, size) or not np.all(np.isfinite(W)) or not np.allclose(W, W.T):
            raise ControlDesignError(
                f"{name} is invalid: allowed a symmetric {size} x {size} matrix of finite numbers "
                f"(one row per {'state' if name == 'Q' else 'input'}: "
                f"{', '.join(sys.state_labels if name == 'Q' else inputs)})"
            )
        least = float(np.linalg.eigvalsh(W).min())
        if least < 0 or (strict and least <= 0):
            raise ControlDesignError(
                f"{name} is invalid (least eigenvalue {least:g}): allowed positive "
                f"{'definite' if strict else 'semidefinite'}"
            )
    # With X a state, A has the trivial zero that no input reaches (w . q is constant): the
    # Riccati equation has no stabilizing solution on the whole space, so the design is made on
    # the invariant subspace l^T x = 0 (l the left null vector of A) that holds every other mode.
    T = np.eye(n)
    if lin.keep_X:
        from scipy.linalg import null_space

        l_vec = null_space(A.T)[:, :1]
        T = null_space(l_vec.T)
    Ar, Br = T.T @ A @ T, T.T @ B
    try:
        Kr, Sr, _ = control.lqr(Ar + alpha * np.eye(len(Ar)), Br, T.T @ Q @ T, R)
    except Exception as exc:  # python-control / slycot: not stabilizable, not detectable
        raise ControlDesignError(
            f"no LQR gain through {', '.join(inputs)} for {sys.name}: {exc}"
        ) from None
    K = np.asarray(Kr, float) @ T.T
    design = LQRDesign(
        params,
        inputs,
        list(sys.state_labels),
        K,
        T @ np.asarray(Sr, float) @ T.T,
        Q,
        R,
        float(alpha),
        _sort_poles(np.linalg.eigvals(A).astype(complex)),
        _sort_poles(np.linalg.eigvals(A - B @ K).astype(complex)),
        sys,
    )
    unstable = design.poles_at(params)
    unstable = unstable[unstable.real >= -alpha]
    if len(unstable):  # e.g. F_in at beta0 = 0: it does not reach the bars
        raise ControlDesignError(
            f"no stabilizing LQR gain through {', '.join(inputs)} for {sys.name}: the poles "
            f"{_poles_text(unstable)} stay unstable (not reachable from it)"
        )
    return design


__all__ = [
    "PolePaths",
    "pole_paths",
    "poles_at",
    "nontrivial_poles",
    "Crossings",
    "load_crossings",
    "Mode",
    "modal_table",
    "PairTest",
    "pair_controllability",
    "LQRDesign",
    "design_report",
    "lqr_design",
]
