"""Experiments on the column's FMU through fmpy, against the linear analysis (``nhfmu.linear``).

* ``fmu_jacobian``: A and B of the FMU itself, by finite differences of its step map;
* ``fmu_frequency_response``: a transfer function identified from small-amplitude co-simulation;
* ``cosimulate``: the FMU in a loop closed by a state feedback u = -K (x - x_eq) read at every
  communication point (or open), with ``decay_rate`` of the result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis.equilibria import Equilibrium
from ...analysis.equilibria import equilibrium as _equilibrium
from ...errors import LinearizationError
from ...linear.statespace import linearization
from ...physics.model import x_is_cyclic
from ...physics.parameters import Parameters
from .host import ColumnInstance, check_output_grid


def fmu_jacobian(
    fmu,
    params: Parameters,
    keep_X: bool | None = None,
    h: float = 0.05,
    eps: float = 1e-5,
    eps_u: float = 1e-4,
    equilibrium: Equilibrium | None = None,
):
    """(A, B) of the FMU itself by central finite differences around the equilibrium.

    ``fmu`` is a ``ColumnInstance`` or an FMU path. Each column perturbs one state (through the
    FMU's start values, re-initialized with fmi2Reset) or one input (the equilibrium restored with
    fmi2SetFMUstate, the input set, one step) by +-eps and takes one communication step h; the
    central differences give the Jacobian of the step map, exp(h [A B; 0 0]) for the FMU's
    zero-order-hold inputs, and the matrix logarithm / h recovers [A B] with no O(h) error.
    The states are those of ``linearization(params, keep_X=keep_X)``."""
    from scipy.linalg import logm

    own = not isinstance(fmu, ColumnInstance)
    runner = ColumnInstance(fmu, params) if own else fmu
    try:
        N = params.N
        eq = equilibrium or _equilibrium(params)
        keep = (not x_is_cyclic(params)) if keep_X is None else bool(keep_X)
        idx = list(range(N)) + ([N] if keep else []) + list(range(N + 1, 2 * N + 1))
        nx, nu = len(idx), N + 1
        y0 = np.concatenate([eq.q, np.zeros(N)])

        def run(y, u=None):
            runner.start(theta=y[:N], omega=y[N + 1 :], X=y[N], inputs=u)
            runner.step(h)
            return runner.state()[idx]

        Phi = np.zeros((nx + nu, nx + nu))
        for k, j in enumerate(idx):
            e = np.zeros(2 * N + 1)
            e[j] = eps
            Phi[:nx, k] = (run(y0 + e) - run(y0 - e)) / (2 * eps)
        runner.start(theta=y0[:N], omega=y0[N + 1 :], X=y0[N])
        snap = runner.get_state()
        try:
            for j in range(nu):
                cols = []
                for sign in (1.0, -1.0):
                    runner.set_state(snap)
                    u = np.zeros(nu)
                    u[j] = sign * eps_u
                    runner.set_inputs(u)
                    runner.step(h)
                    cols.append(runner.state()[idx])
                Phi[:nx, nx + j] = (cols[0] - cols[1]) / (2 * eps_u)
        finally:
            runner.free_state(snap)
        Phi[nx:, nx:] = np.eye(nu)
        L = np.real(logm(Phi)) / h
        return L[:nx, :nx], L[:nx, nx:]
    finally:
        if own:
            runner.close()


def fmu_frequency_response(
    fmu,
    params: Parameters,
    omegas,
    input: str = "torque[1]",
    output: str | None = None,
    amplitude: float = 1e-3,
    settle: float = 35.0,
    fit: float = 10.0,
    samples: int = 64,
):
    """The frequency response input -> output identified from small-amplitude co-simulation of the
    FMU.

    For each omega the FMU starts at rest at the (stable) equilibrium and is driven by
    u_k = amplitude sin(omega t_k), held over each communication step h = T / ``samples``
    (T = 2 pi / omega); after ``settle`` seconds (whole periods) the output samples over
    ``fit`` seconds (whole periods, at least one) give the complex amplitude Y of the fundamental
    (a DFT bin). The response is Y / (U ZOH(j omega)) with U = -j amplitude and
    ZOH(j omega) = (1 - exp(-j omega h)) / (j omega h) the zero-order hold's fundamental, so it
    is comparable with G(j omega) of the continuous linear system. Returns complex values, and
    output defaults to theta[N]. Outputs are taken as deviations from their equilibrium values."""
    output = output or f"theta[{params.N}]"
    own = not isinstance(fmu, ColumnInstance)
    runner = ColumnInstance(fmu, params, rtol=1e-10) if own else fmu
    try:
        eq = _equilibrium(params)
        N = params.N
        out = []
        for w in np.atleast_1d(np.asarray(omegas, float)):
            T = 2 * np.pi / w
            h = T / samples
            n_settle = int(np.ceil(settle / T)) * samples
            n_fit = max(1, int(np.ceil(fit / T))) * samples
            runner.start(theta=eq.q[:N], omega=np.zeros(N), X=eq.q[N])
            y_ref = runner.get([output])[0]
            ys = np.empty(n_settle + n_fit)
            for k in range(n_settle + n_fit):
                ys[k] = runner.get([output])[0] - y_ref
                runner.set({input: amplitude * np.sin(w * k * h)})
                runner.step(h)
            k = np.arange(n_settle, n_settle + n_fit)
            Y = 2.0 / n_fit * np.sum(ys[n_settle:] * np.exp(-1j * w * k * h))
            zoh = (1 - np.exp(-1j * w * h)) / (1j * w * h)
            out.append(Y / (-1j * amplitude * zoh))
        return np.array(out)
    finally:
        if own:
            runner.close()


@dataclass(frozen=True)
class LoopRun:
    """Samples at the communication points t_k of an fmpy co-simulation of the FMU: the states
    x = [theta, omega] the controller read, the block position X, the reaction p and the applied
    input u_k (held over [t_k, t_k + h])."""

    t: np.ndarray
    x: np.ndarray
    X: np.ndarray
    p: np.ndarray
    u: np.ndarray

    @property
    def norm(self) -> np.ndarray:
        """|x| at each communication point."""
        return np.linalg.norm(self.x, axis=1)


def cosimulate(
    fmu,
    params: Parameters,
    t_end: float,
    h: float = 0.01,
    K=None,
    input: str = "torque[1]",
    theta0=0.0,
    omega0=0.01,
    rtol: float = 1e-10,
    memory_budget: float | None = None,
) -> LoopRun:
    """Co-simulate the nonlinear FMU (a ``ColumnInstance`` or a path) from theta(0) = theta0,
    thetadot(0) = omega0 over [0, t_end] with communication step h. With ``K`` (the gain of an
    ``LQRDesign`` on the states [theta, omega] of the straight column) the loop is closed: at each
    communication point the controller reads the FMU's outputs theta[i], omega[i] and writes
    ``input`` = -K (x - x_eq) for the next step; without K the loop is open (input 0). A result
    grid over ``memory_budget`` (``host.memory_budget``: 2 GiB by default) is refused before the
    run (``OutputGridError``)."""
    check_output_grid(
        t_end,
        h,
        2 * params.N + 4,  # t, theta, omega, X, p, u
        budget=memory_budget,
        what="cosimulate's result",
        names=("t_end", "h"),
    )
    own = not isinstance(fmu, ColumnInstance)
    runner = ColumnInstance(fmu, params, rtol=rtol) if own else fmu
    try:
        lin = linearization(params)
        if lin.keep_X:
            raise LinearizationError(
                "cosimulate feeds back [theta, omega]: it needs a case where X is cyclic"
            )
        N = params.N
        names = lin.states
        x_eq = lin.state_offsets
        runner.start(
            theta=np.asarray(theta0, float) + lin.equilibrium.q[:N],
            omega=omega0,
            X=lin.equilibrium.q[N],
        )
        n = int(round(t_end / h))
        gain = None if K is None else np.asarray(K, float).ravel()
        xs, Xs, ps, us = (
            np.empty((n + 1, len(names))),
            np.empty(n + 1),
            np.empty(n + 1),
            np.zeros(n + 1),
        )
        read = names + ["X", "p"]
        for k in range(n + 1):
            values = runner.get(read)
            xs[k], Xs[k], ps[k] = values[: len(names)], values[-2], values[-1]
            if k == n:
                break
            if gain is not None:
                us[k] = -float(gain @ (xs[k] - x_eq))
                runner.set({input: us[k]})
            runner.step(h)
        us[n] = us[n - 1] if n else 0.0
        return LoopRun(np.arange(n + 1) * h, xs, Xs, ps, us)
    finally:
        if own:
            runner.close()


def decay_rate(t, norm, t_from: float, t_to: float) -> float:
    """The least-squares slope of log(norm) over [t_from, t_to]: the observed exponential rate."""
    t, norm = np.asarray(t), np.asarray(norm)
    sel = (t >= t_from) & (t <= t_to)
    return float(np.polyfit(t[sel], np.log(norm[sel]), 1)[0])


__all__ = ["LoopRun", "cosimulate", "decay_rate", "fmu_frequency_response", "fmu_jacobian"]
