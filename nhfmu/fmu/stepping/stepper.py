"""The stateful stepper of the nonlinear column, as the co-simulation FMU drives it.

``Simulation`` owns an adaptive DOP853 integrator (the coefficients of scipy's DOP853 and a PI
step-size control, re-implemented so that its whole state is a handful of floats and arrays)
whose state persists across communication steps: the integrator runs freely in time, and the
values at a communication point come from the 7th-order dense output of the step it falls in. It
is restarted from the current communication point only when an input or a tunable parameter
changes.

The right-hand side is generated code (``nhfmu.fmu.stepping.codegen``): the equations of
``nhfmu.physics.model.Column`` unrolled for one N with the constants of one parameter set inlined.

The integration state is z = [theta(N), X, omega(N), E_diss, W_in].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from ...errors import NonFiniteStateError, SimulationError, SingularConstraintError
from ...physics.dynamics import DEFAULT_OMEGA0
from ...physics.model import Column
from ...physics.parameters import Parameters, with_tunables
from ..core.integrator import (
    ATOL_RATIO,
    ERR_EXP,
    ERR_OLD_FLOOR,
    MAX_FACTOR,
    MAX_STEPS,
    MIN_FACTOR,
    PI_ALPHA,
    PI_BETA,
    SAFETY,
)
from .codegen import FastColumn, compile_core, overflow_error
from .restarts import (
    foreign_state_message,
    inputs_change,
    new_inputs,
    parameters_change,
    restart_message,
)

#: what Python float arithmetic raises in the generated core on an overflowed (or infinite) state
_FLOAT_FAILURES = (ValueError, OverflowError, ZeroDivisionError)


# --- DOP853 (scipy's coefficients and control) -----------------------------------------------
_NS = _dop.N_STAGES
_A = _dop.A[:_NS, :_NS]
_B = _dop.B
_C = _dop.C[:_NS]
_E3, _E5, _D = _dop.E3, _dop.E5, _dop.D
_A_EXTRA = _dop.A[_NS + 1 :]
_C_EXTRA = _dop.C[_NS + 1 :]
assert _dop.INTERPOLATOR_POWER == 7  # the dense output's Horner form (Simulation._dense)
_A_ROWS = [(_A[s, :s].copy(), float(_C[s])) for s in range(1, _NS)]
_X_ROWS = [(_A_EXTRA[i, : _NS + 1 + i].copy(), float(_C_EXTRA[i])) for i in range(len(_C_EXTRA))]


@dataclass
class StepperState:
    """Everything the future of a Simulation depends on (a snapshot for get/set FMU state)."""

    params: Parameters
    Q: tuple | None
    inputs: tuple
    t: float
    z: np.ndarray
    f: np.ndarray
    h_abs: float
    err_old: float
    t_old: float | None
    z_old: np.ndarray | None
    F: np.ndarray | None
    time: float
    n_steps: int
    n_rejected: int
    n_restarts: int
    rtol: float
    atol: float

    engine = "the Python stepper"


class Simulation:
    """The nonlinear column advanced over communication steps (see the module docstring).

    ``advance(t_end)`` moves the communication time to t_end; ``outputs()`` gives the FMU's outputs
    there; ``set_inputs`` / ``set_parameters`` change the inputs or tunable parameters for the next
    steps (restarting the integrator only when a value really changes)."""

    engine = "the Python stepper"

    def __init__(
        self,
        params: Parameters,
        theta0=None,
        omega0=None,
        X0: float = 0.0,
        rtol: float = 1e-8,
        atol: float | None = None,
        t0: float = 0.0,
        log=None,
    ):
        N = params.N
        self.N = N
        self.rtol = float(rtol)
        self.atol = float(atol) if atol is not None else ATOL_RATIO * self.rtol
        self.log = log or (lambda msg: None)
        theta = (
            [0.0] * N
            if theta0 is None
            else [float(v) for v in np.broadcast_to(np.asarray(theta0, float), (N,))]
        )
        omega = (
            [DEFAULT_OMEGA0] * N
            if omega0 is None
            else [float(v) for v in np.broadcast_to(np.asarray(omega0, float), (N,))]
        )
        self._set_model(params)
        self.inputs = (0.0, (0.0,) * N)
        self.Q = None
        z0 = theta + [float(X0)] + omega + [0.0, 0.0]
        if not all(math.isfinite(v) for v in z0):
            raise SimulationError(f"non-finite initial state {z0}")
        self.t = float(t0)
        self.time = float(t0)
        self.z = np.array(z0)
        self.n_steps = self.n_rejected = self.n_restarts = 0
        self._start(initial=True)

    # --- model and restarts ----------------------------------------------------------
    def _set_model(self, params: Parameters):
        self.params = params
        self.column = Column(params)
        self.fast = FastColumn(self.column)
        self._core = compile_core(self.fast)

    def _eval(self, z: list, want_p):
        """The generated core at z; what Python's float arithmetic raises on a state too large
        (math.sin of an infinity: ValueError, x ** 2: OverflowError) becomes NonFiniteStateError."""
        try:
            return self._core(z, self.Q, want_p)
        except _FLOAT_FAILURES:
            raise overflow_error() from None

    def _fun(self, z):
        try:
            return np.array(self._core(z.tolist(), self.Q, False))
        except _FLOAT_FAILURES:
            raise overflow_error() from None

    def _start(self, initial=False):
        """(Re)start the integrator at (self.t, self.z): new derivative, no dense interval, and
        for a first start the initial step size. Raises SimulationError, whatever goes wrong."""
        self.t_old = self.z_old = self.F = None
        self._rows = None
        self.err_old = ERR_OLD_FLOOR
        try:
            with np.errstate(all="ignore"):
                f = self._fun(self.z)
                if not np.all(np.isfinite(f)):
                    raise SimulationError(
                        f"non-finite derivative at the start (t = {self.t:.9g} s): "
                        f"the state {self.z.tolist()} is too large"
                    )
                self.f = f
                if initial or not getattr(self, "h_abs", None):
                    self.h_abs = self._initial_step()
        except (SingularConstraintError, NonFiniteStateError) as exc:
            raise SimulationError(str(exc)) from None

    def _initial_step(self):
        z, f0 = self.z, self.f
        scale = self.atol + np.abs(z) * self.rtol
        rms = lambda v: float(np.sqrt(np.mean(v * v)))  # noqa: E731
        d0, d1 = rms(z / scale), rms(f0 / scale)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        if not 0.0 < h0 < math.inf:
            raise SimulationError(
                f"initial step size {h0!r} at t = {self.t:.9g} s: the state "
                f"{z.tolist()} is too large (its norms overflow)"
            )
        f1 = self._fun(z + h0 * f0)
        d2 = rms((f1 - f0) / scale) / h0
        h1 = (
            max(1e-6, h0 * 1e-3)
            if (d1 <= 1e-15 and d2 <= 1e-15)
            else (0.01 / max(d1, d2)) ** (1 / 8)
        )
        h = min(100 * h0, h1)
        if not 0.0 < h < math.inf:
            raise SimulationError(
                f"initial step size {h!r} at t = {self.t:.9g} s: the state "
                f"{z.tolist()} is too large"
            )
        return h

    def _restart_at_time(self, reason: str):
        """Bring the integrator back to the communication time and restart it there."""
        if self.t != self.time:
            self.z = np.array(self._dense(self.time))
            self.t = self.time
        self.n_restarts += 1
        self._start()
        self.log(restart_message(self.time, reason))

    def set_inputs(self, F_in: float, torque) -> None:
        new = new_inputs(self.inputs, F_in, torque)
        if new is None:
            return
        old = self.inputs
        self.inputs = new
        zero = new[0] == 0.0 and not any(new[1])
        self.Q = None if zero else self.column.generalized_input(new[0], new[1]).tolist()
        self._restart_at_time(inputs_change(old, new))

    def set_parameters(self, changes: dict) -> None:
        """Change tunable parameters ({'F': 80.0, 'ci': 1.0}); validates (ParameterError) first."""
        params = with_tunables(self.params, changes)
        if params == self.params:
            return
        old = self.params
        self._set_model(params)
        if self.Q is not None:
            self.Q = self.column.generalized_input(self.inputs[0], self.inputs[1]).tolist()
        self._restart_at_time(parameters_change(old, params))

    # --- stepping ------------------------------------------------------------------------
    def _step(self, t_end):
        with np.errstate(
            all="ignore"
        ):  # overflow shows as a non-finite error norm: the step is rejected
            self._step_impl(t_end)

    def _step_impl(self, t_end):
        t, z, f = self.t, self.z, self.f
        rtol, atol = self.rtol, self.atol
        # 10 ulp of max(|t|, |t_end|), as dop853.c: 10 ulp of t alone vanish at t = 0 (5e-323); a
        # shorter step cannot be told apart in time values of t_end's size
        scale = max(abs(t), abs(t_end))
        min_step = 10.0 * (float(np.nextafter(scale, np.inf)) - scale)
        h_abs = self.h_abs
        rejected = False
        K = np.empty((_dop.N_STAGES_EXTENDED, z.size))
        fun = self._fun
        while True:
            if h_abs < min_step:
                raise SimulationError(f"step size {h_abs:.3g} s underflow at t = {t:.9g} s")
            h = h_abs
            K[0] = f
            try:
                for s, (arow, _c) in enumerate(_A_ROWS, start=1):
                    K[s] = fun(z + (arow @ K[:s]) * h)
                z_new = z + h * (_B @ K[:_NS])
                f_new = fun(z_new)
            except SingularConstraintError as exc:
                raise SimulationError(f"at t = {t:.9g} s: {exc}") from None
            except NonFiniteStateError:
                err = math.inf  # a stage overflowed: reject the step
            else:
                K[_NS] = f_new
                scale = atol + np.maximum(np.abs(z), np.abs(z_new)) * rtol
                err5 = (_E5 @ K[: _NS + 1]) / scale
                err3 = (_E3 @ K[: _NS + 1]) / scale
                e5, e3 = float(err5 @ err5), float(err3 @ err3)
                if e5 == 0.0 and e3 == 0.0:
                    err = 0.0
                else:
                    err = h * e5 / math.sqrt((e5 + 0.01 * e3) * z.size)
            if not math.isfinite(err):
                err = math.inf
            if err < 1:
                factor = (
                    MAX_FACTOR
                    if err == 0
                    else min(MAX_FACTOR, SAFETY * err**-PI_ALPHA * self.err_old**PI_BETA)
                )
                if rejected:
                    factor = min(1.0, factor)
                self.h_abs = h_abs * factor
                self.err_old = max(err, ERR_OLD_FLOOR)
                break
            h_abs *= max(MIN_FACTOR, SAFETY * err**ERR_EXP)
            rejected = True
            self.n_rejected += 1
        if not np.all(np.isfinite(z_new)):
            raise SimulationError(f"non-finite state at t = {t + h:.9g} s")
        if t + h >= t_end:
            # the step reaches t_end, a communication point lies in it: its dense output
            try:
                for i, (arow, _c) in enumerate(_X_ROWS):
                    s = _NS + 1 + i
                    K[s] = fun(z + (arow @ K[:s]) * h)
            except (SingularConstraintError, NonFiniteStateError) as exc:
                raise SimulationError(f"at t = {t:.9g} s: {exc}") from None
            F = np.empty((_dop.INTERPOLATOR_POWER, z.size))
            dz = z_new - z
            F[0] = dz
            F[1] = h * f - dz
            F[2] = 2 * dz - h * (f_new + f)
            F[3:] = h * (_D @ K)
            self.t_old, self.z_old, self.F = t, z, F
        else:  # none is asked for: 3 evaluations of 15 saved (as in the C core)
            self.t_old = self.z_old = self.F = None
        self._rows = None
        self.t, self.z, self.f = t + h, z_new, f_new
        self.n_steps += 1

    def _dense(self, t) -> list:
        """z(t) in the last step [t_old, t] as floats: each component's polynomial
        z_old + x (F0 + (1-x) (F1 + x (F2 + (1-x) (F3 + ...)))) by Horner's rule, its coefficients
        taken out of the arrays once per step (for the column's few components floats are faster
        than numpy)."""
        if t == self.t:
            return self.z.tolist()
        rows = self._rows
        if rows is None:
            rows = self._rows = list(zip(self.z_old.tolist(), self.F.T.tolist(), strict=True))
        x = (t - self.t_old) / (self.t - self.t_old)
        y = 1.0 - x
        return [
            z0 + x * (f0 + y * (f1 + x * (f2 + y * (f3 + x * (f4 + y * (f5 + x * f6))))))
            for z0, (f0, f1, f2, f3, f4, f5, f6) in rows
        ]

    def advance(self, t_end: float) -> None:
        """Move the communication time to t_end (>= the current time); raises SimulationError."""
        t_end = float(t_end)
        if not t_end >= self.time:
            raise SimulationError(f"cannot go back in time from {self.time!r} to {t_end!r}")
        steps = 0
        while self.t < t_end:
            if steps == MAX_STEPS:
                raise SimulationError(
                    f"more than {MAX_STEPS} integrator steps from t = {self.time:.9g} s to "
                    f"{t_end:.9g} s: stopped at t = {self.t:.9g} s"
                )
            self._step(t_end)
            steps += 1
        self.time = t_end
        self._out = None

    def state_vector(self) -> np.ndarray:
        """z at the communication time."""
        return np.array(self._dense(self.time))

    def outputs(self) -> dict:
        """The outputs at the communication time (computed once per communication point)."""
        out = getattr(self, "_out", None)
        if out is None:
            try:
                out = self._out = self._eval(self._dense(self.time), True)
            except (SingularConstraintError, NonFiniteStateError) as exc:
                raise SimulationError(str(exc)) from None
        return out

    def outputs_flat(self) -> list:
        """The outputs at the communication time as one list, in the order of OUTPUTS (per-bar ones
        expanded): what the FMU's getReal returns."""
        try:
            return self._eval(self._dense(self.time), 2)
        except (SingularConstraintError, NonFiniteStateError) as exc:
            raise SimulationError(str(exc)) from None

    # --- snapshot ----------------------------------------------------------------------
    def get_state(self) -> StepperState:
        cp = lambda a: None if a is None else a.copy()  # noqa: E731
        return StepperState(
            self.params,
            None if self.Q is None else tuple(self.Q),
            self.inputs,
            self.t,
            self.z.copy(),
            self.f.copy(),
            self.h_abs,
            self.err_old,
            self.t_old,
            cp(self.z_old),
            cp(self.F),
            self.time,
            self.n_steps,
            self.n_rejected,
            self.n_restarts,
            self.rtol,
            self.atol,
        )

    def set_state(self, st: StepperState) -> None:
        if not isinstance(st, StepperState):
            raise SimulationError(foreign_state_message(st, self))
        if st.params is not self.params and st.params != self.params:
            self._set_model(st.params)
        cp = lambda a: None if a is None else a.copy()  # noqa: E731
        self.Q = None if st.Q is None else list(st.Q)
        self.inputs = st.inputs
        self.t, self.z, self.f, self.h_abs = st.t, st.z.copy(), st.f.copy(), st.h_abs
        self.err_old = st.err_old
        self.t_old, self.z_old, self.F = st.t_old, cp(st.z_old), cp(st.F)
        self._rows = None
        self.time, self.n_steps, self.n_rejected, self.n_restarts = (
            st.time,
            st.n_steps,
            st.n_rejected,
            st.n_restarts,
        )
        self.rtol, self.atol = st.rtol, st.atol
        self._out = None


__all__ = [
    "ATOL_RATIO",
    "ERR_EXP",
    "ERR_OLD_FLOOR",
    "MAX_FACTOR",
    "MAX_STEPS",
    "MIN_FACTOR",
    "PI_ALPHA",
    "PI_BETA",
    "SAFETY",
    "Simulation",
    "StepperState",
    "foreign_state_message",
    "inputs_change",
    "parameters_change",
    "restart_message",
]
