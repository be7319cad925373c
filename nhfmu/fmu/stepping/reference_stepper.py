"""The column FMU's stepper where it has no compiled core (built without a C compiler, or its
library fails to load): the readable reference itself, ``nhfmu.physics.model.Column`` as
``nhfmu.physics.dynamics`` integrates it (``ledger_derivative``), through scipy's ``DOP853`` at the
FMU's rtol and atol = ATOL_RATIO * rtol, with the interface of
``nhfmu.fmu.stepping.compiled_stepper.CompiledSimulation``.

scipy's solver is stepped by hand (so that the steps of one advance are counted and bounded by
MAX_STEPS) and lands on every communication point (its ``t_bound``): no dense output, and the
future depends only on (t, z, the step size proposed, inputs, parameters), which is the FMU state
(``ReferenceState``: picklable, and a restored state continues bit for bit). The solver is built
anew where the inputs or tunable parameters change, as the compiled core restarts its integrator.
The refusals and failures are the compiled core's in its words (``nhfmu.fmu.stepping.restarts``)
where the two integrators meet the same case; the step-size control is scipy's (no PI control),
so the steps and the last digits differ from the core's: the two agree to the integration
tolerance (``tests/fmu/test_compiled_stepper.py``). Its cost: docs/performance.md.

The integration state is z = [theta(N), X, omega(N), E_diss, W_in].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import DOP853

from ...errors import NonFiniteStateError, SimulationError, SingularConstraintError
from ...physics.dynamics import DEFAULT_OMEGA0, ledger_derivative
from ...physics.model import Column
from ...physics.parameters import Parameters, with_tunables
from ..core.integrator import ATOL_RATIO, MAX_STEPS
from ..variables import OUTPUTS
from .restarts import (
    foreign_state_message,
    inputs_change,
    new_inputs,
    parameters_change,
    restart_message,
)

#: what steps this path (for the log and a refused foreign state)
ENGINE = "the reference model (nhfmu.physics) on scipy's DOP853"
#: right-hand sides scipy's DOP853 evaluates per attempted step (its stages after the first, and
#: the derivative at the new point): rejected steps are counted from the evaluations
EVALUATIONS_PER_STEP = DOP853.n_stages
#: the error of an output at a state that is not finite (the compiled core's words)
OVERFLOW = "non-finite state (overflow)"


@dataclass(frozen=True)
class ReferenceState:
    """Everything the future of a ReferenceSimulation depends on (get/set FMU state)."""

    params: Parameters
    inputs: tuple
    time: float
    z: tuple
    h_abs: float
    rtol: float
    counters: tuple

    engine = ENGINE


class ReferenceSimulation:
    """The nonlinear column of ``nhfmu.physics`` advanced over communication steps (see the module
    docstring): ``advance(t_end)``, ``outputs_flat()``, ``set_inputs`` / ``set_parameters``
    (restarting the integrator where a value really changes), ``get_state`` / ``set_state``."""

    engine = ENGINE

    def __init__(
        self,
        params: Parameters,
        theta0=None,
        omega0=None,
        X0: float = 0.0,
        rtol: float = 1e-8,
        t0: float = 0.0,
        log=None,
    ):
        N = self.N = params.N
        self.rtol = float(rtol)
        self.atol = ATOL_RATIO * self.rtol
        self.log = log or (lambda msg: None)
        self._set_model(params)
        theta = [0.0] * N if theta0 is None else [float(v) for v in theta0]
        omega = [DEFAULT_OMEGA0] * N if omega0 is None else [float(v) for v in omega0]
        z0 = theta + [float(X0)] + omega + [0.0, 0.0]
        if not all(math.isfinite(v) for v in z0):
            raise SimulationError(f"non-finite initial state {z0}")
        self.inputs = (0.0, (0.0,) * N)
        self._Q = None
        self.time = float(t0)
        self.z = np.array(z0)
        self.n_steps = self.n_rejected = self.n_restarts = 0
        self._start(None)

    # --- model and restarts ------------------------------------------------------------------
    def _set_model(self, params: Parameters) -> None:
        self.params = params
        self.column = Column(params)

    def _derivative(self, t, z):
        """dz/dt for scipy: NaN where a stage overflowed (scipy then rejects the step), a
        SingularConstraintError where a_X vanishes."""
        if not np.all(np.isfinite(z)):
            return np.full(z.size, math.nan)
        try:
            return ledger_derivative(self.column, z, self._Q)
        except np.linalg.LinAlgError:  # an exactly singular bordered matrix: no finite derivative
            return np.full(z.size, math.nan)

    def _start(self, h_abs: float | None) -> None:
        """A new solver at (time, z): its first step ``h_abs`` (None: scipy's initial step
        selection). Raises SimulationError where the state is too large or the constraint
        singular."""
        try:
            with np.errstate(all="ignore"):
                solver = DOP853(
                    self._derivative,
                    self.time,
                    self.z,
                    math.inf,
                    rtol=self.rtol,
                    atol=self.atol,
                    first_step=h_abs,
                )
        except SingularConstraintError as exc:
            raise SimulationError(str(exc)) from None
        state = self.z.tolist()
        if not np.all(np.isfinite(solver.f)):
            raise SimulationError(
                f"non-finite derivative at the start (t = {self.time:.9g} s): the state {state} "
                "is too large"
            )
        if not 0.0 < solver.h_abs < math.inf:
            raise SimulationError(
                f"initial step size {float(solver.h_abs)!r} at t = {self.time:.9g} s: the state "
                f"{state} is too large"
            )
        self._solver = solver

    def _restart(self, reason: str) -> None:
        self.n_restarts += 1
        self._start(self._solver.h_abs)
        self.log(restart_message(self.time, reason))

    def set_inputs(self, F_in: float, torque) -> None:
        new = new_inputs(self.inputs, F_in, torque)
        if new is None:
            return
        old, self.inputs = self.inputs, new
        self._Q = self._generalized_input()
        self._restart(inputs_change(old, new))

    def _generalized_input(self):
        F_in, torque = self.inputs
        zero = F_in == 0.0 and not any(torque)
        return None if zero else self.column.generalized_input(F_in, torque)

    def set_parameters(self, changes: dict) -> None:
        """Change tunable parameters ({'F': 80.0, 'ci': 1.0}); validates (ParameterError) first."""
        params = with_tunables(self.params, changes)
        if params == self.params:
            return
        old = self.params
        self._set_model(params)
        self._Q = self._generalized_input()
        self._restart(parameters_change(old, params))

    # --- stepping and values -------------------------------------------------------------------
    def advance(self, t_end: float) -> None:
        """Move the communication time to t_end (>= the current time); raises SimulationError."""
        t_end = float(t_end)
        if not t_end >= self.time:
            raise SimulationError(f"cannot go back in time from {self.time!r} to {t_end!r}")
        solver = self._solver
        solver.t_bound, solver.status = t_end, "running"
        evaluations, steps = solver.nfev, 0
        # 10 ulp of max(|t|, |t_end|), as the C core's floor (scipy's own, 10 ulp of t alone,
        # vanishes at t = 0: 5e-323): a shorter step cannot be told apart in times of t_end's size
        scale = max(abs(self.time), abs(t_end))
        min_step = 10.0 * (math.nextafter(scale, math.inf) - scale)
        while solver.status == "running":
            if steps == MAX_STEPS:
                raise SimulationError(
                    f"more than {MAX_STEPS} integrator steps from t = {self.time:.9g} s to "
                    f"{t_end:.9g} s: stopped at t = {solver.t:.9g} s"
                )
            t, proposed = solver.t, solver.h_abs
            try:
                with np.errstate(all="ignore"):
                    solver.step()
            except SingularConstraintError as exc:
                raise SimulationError(f"at t = {t:.9g} s: {exc}") from None
            if solver.status == "failed":  # rejected down to scipy's floor, 10 ulp of t
                floor = 10.0 * (math.nextafter(t, math.inf) - t)
                raise SimulationError(f"step size < {floor:.3g} s underflow at t = {t:.9g} s")
            attempts = (solver.nfev - evaluations) // EVALUATIONS_PER_STEP
            evaluations = solver.nfev
            self.n_steps += 1
            self.n_rejected += attempts - 1
            steps += 1
            if not np.all(np.isfinite(solver.y)):
                raise SimulationError(f"non-finite state at t = {solver.t:.9g} s")
            if attempts == 1 and solver.status == "finished":
                # a step cut short to land on t_end: the next one starts from the size before
                solver.h_abs = max(solver.h_abs, proposed)
            elif solver.h_abs < min_step:
                raise SimulationError(
                    f"step size {solver.h_abs:.3g} s underflow at t = {solver.t:.9g} s"
                )
        self.time, self.z = t_end, solver.y

    def outputs_flat(self) -> list:
        """The outputs at the communication time in the order of OUTPUTS (per-bar ones expanded)."""
        N, z = self.N, self.z
        if not np.all(np.isfinite(z)):
            raise SimulationError(OVERFLOW)
        try:
            with np.errstate(all="ignore"):
                seen = self.column.observe(z[: 2 * N + 1], self._Q)
        except (SingularConstraintError, NonFiniteStateError) as exc:
            raise SimulationError(str(exc)) from None
        values = {
            "theta": z[:N].tolist(),
            "omega": z[N + 1 : 2 * N + 1].tolist(),
            "X": float(z[N]),
            "Xdot": float(seen["qdot"][N]),
            "E_diss": float(z[2 * N + 1]),
            "W_in": float(z[2 * N + 2]),
        }
        flat = []
        for base, _, _, per_bar in OUTPUTS:
            value = values[base] if base in values else float(seen[base])
            flat.extend(value if per_bar else [value])
        return flat

    def state_vector(self) -> list:
        """z = [theta, X, omega, E_diss, W_in] at the communication time."""
        return self.z.tolist()

    @property
    def counters(self) -> tuple[int, int, int]:
        """(accepted steps, rejected steps, restarts) so far."""
        return (self.n_steps, self.n_rejected, self.n_restarts)

    # --- snapshot ------------------------------------------------------------------------------
    def get_state(self) -> ReferenceState:
        return ReferenceState(
            self.params,
            self.inputs,
            self.time,
            tuple(self.z.tolist()),
            float(self._solver.h_abs),
            self.rtol,
            self.counters,
        )

    def set_state(self, st: ReferenceState) -> None:
        if not isinstance(st, ReferenceState):
            raise SimulationError(foreign_state_message(st, self))
        if st.params != self.params:
            self._set_model(st.params)
        self.inputs, self.time, self.z = st.inputs, st.time, np.array(st.z)
        self.rtol, self.atol = st.rtol, ATOL_RATIO * st.rtol
        self.n_steps, self.n_rejected, self.n_restarts = st.counters
        self._Q = self._generalized_input()
        self._start(st.h_abs)


__all__ = ["ENGINE", "ReferenceSimulation", "ReferenceState"]
