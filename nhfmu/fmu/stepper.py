"""The stateful stepper of the nonlinear column, as the co-simulation FMU drives it.

``Simulation`` owns an adaptive DOP853 integrator (the coefficients and the step-size control
of scipy's DOP853, re-implemented so that its whole state is a handful of floats and arrays)
whose state persists across communication steps: the integrator runs freely in time, and the
values at a communication point come from its 7th-order dense output. It is restarted from
the current communication point only when an input or a tunable parameter changes.

The right-hand side is generated code (``generate_core_source`` / ``compile_core``): the equations
of ``nhfmu.model.Column`` unrolled for one N in plain Python floats, with the constants of one
parameter set (``FastColumn``) inlined and Xdot and Xddot eliminated through the constraint
(null-space form, an N x N system instead of the bordered (N+2) x (N+2) one). The tests check it
against ``Column.state_derivative`` / ``Column.observe``.

The integration state is z = [theta(N), X, omega(N), E_diss, W_in].
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from .dynamics import DEFAULT_OMEGA0
from .model import Column, SingularConstraintError
from .parameters import ParameterError, Parameters, ParameterSpec, tunable_replace

# --- the FMU-only parameters: initial state and solver (the physical ones live in parameters.py)
START_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec("theta_start", "real", "rad", "initial rotation of bar i", lambda N, i: 0.0, per_bar=True),
    ParameterSpec("omega_start", "real", "rad/s", "initial rotation rate of bar i",
                  lambda N, i: DEFAULT_OMEGA0, per_bar=True),
    ParameterSpec("X_start", "real", "m", "initial position of the sliding block (its velocity "
                  "follows from the constraint)", 0.0),
    ParameterSpec("rtol", "real", "1", "relative tolerance of the internal adaptive integrator (DOP853)",
                  1e-8, minimum=1e-14, maximum=1e-2),
)
START = {spec.name: spec for spec in START_SPECS}

#: absolute tolerance = ATOL_RATIO * rtol (the same ratio as nhfmu.dynamics.integrate's defaults)
ATOL_RATIO = 1e-2


class SimulationError(RuntimeError):
    """The integrator cannot continue (singular constraint, step size underflow, non-finite state)."""


#: what Python float arithmetic raises in the generated core on an overflowed (or infinite) state
_FLOAT_FAILURES = (ValueError, OverflowError, ZeroDivisionError)


class NonFiniteStateError(ArithmeticError):
    """The right-hand side was handed a non-finite state (an overflowed stage of a too-long step:
    the step is rejected; at a start or a communication point the simulation cannot continue)."""


class FastColumn:
    """The constants of one parameter set that the generated right-hand side inlines (plain floats
    and nested lists, from ``Column``'s inertia and damping chains); ``compile_core`` turns them
    into the function core(z, Q, want_p)."""

    def __init__(self, column: Column):
        p = column.params
        self.N = p.N
        tl = lambda a: np.asarray(a, dtype=float).tolist()  # noqa: E731
        self.mu, self.s, self.Mxx = tl(column.inertia.mu), tl(column.inertia.s), float(column.inertia.total)
        self.IrL = float(column.inertia.rotational[-1, -1])
        self.mu_c, self.s_c, self.Cxx = tl(column.damping.mu), tl(column.damping.s), float(column.damping.total)
        self.rot_c = tl(column.damping.rotational)
        self.k = [float(v) for v in p.k]
        self.l = [float(v) for v in p.l]
        self.L = float(sum(self.l))
        self.spring = column.spring
        self.violin = column.violin
        self.K, self.Delta, self.F = float(p.K), float(p.Delta), float(p.F)
        self.sinb, self.cosb = math.sin(float(p.beta0)), math.cos(float(p.beta0))


def _solve_spd(A, b):
    """Solve the small symmetric positive definite system A x = b (Cholesky, in place on copies)."""
    n = len(b)
    if n == 1:
        return [b[0] / A[0][0]]
    if n == 2:
        a00, a01, a11 = A[0][0], A[0][1], A[1][1]
        det = a00 * a11 - a01 * a01
        return [(a11 * b[0] - a01 * b[1]) / det, (a00 * b[1] - a01 * b[0]) / det]
    Lm = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            v = A[i][j] - sum(Lm[i][k] * Lm[j][k] for k in range(j))
            Lm[i][j] = math.sqrt(v) if i == j else v / Lm[j][j]
    y = [0.0] * n
    for i in range(n):
        y[i] = (b[i] - sum(Lm[i][k] * y[k] for k in range(i))) / Lm[i][i]
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(Lm[k][i] * x[k] for k in range(i + 1, n))) / Lm[i][i]
    return x


# --- DOP853 (scipy's coefficients and control) -----------------------------------------------
_NS = _dop.N_STAGES
_A = _dop.A[:_NS, :_NS]
_B = _dop.B
_C = _dop.C[:_NS]
_E3, _E5, _D = _dop.E3, _dop.E5, _dop.D
_A_EXTRA = _dop.A[_NS + 1:]
_C_EXTRA = _dop.C[_NS + 1:]
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_ERR_EXP = -1.0 / 8.0  # error estimator order 7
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
    t_old: float | None
    z_old: np.ndarray | None
    F: np.ndarray | None
    time: float
    n_steps: int
    n_rejected: int
    n_restarts: int
    rtol: float
    atol: float


class Simulation:
    """The nonlinear column advanced over communication steps (see the module docstring).

    ``advance(t_end)`` moves the communication time to t_end; ``outputs()`` gives the FMU's outputs
    there; ``set_inputs`` / ``set_parameters`` change the inputs or tunable parameters for the next
    steps (restarting the integrator only when a value really changes)."""

    def __init__(self, params: Parameters, theta0=None, omega0=None, X0: float = 0.0, rtol: float = 1e-8,
                 atol: float | None = None, t0: float = 0.0, log=None):
        N = params.N
        self.N = N
        self.rtol = float(rtol)
        self.atol = float(atol) if atol is not None else ATOL_RATIO * self.rtol
        self.log = log or (lambda msg: None)
        theta = [0.0] * N if theta0 is None else [float(v) for v in np.broadcast_to(np.asarray(theta0, float), (N,))]
        omega = ([DEFAULT_OMEGA0] * N if omega0 is None
                 else [float(v) for v in np.broadcast_to(np.asarray(omega0, float), (N,))])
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
            raise _overflow() from None

    def _fun(self, z):
        try:
            return np.array(self._core(z.tolist(), self.Q, False))
        except _FLOAT_FAILURES:
            raise _overflow() from None

    def _start(self, initial=False):
        """(Re)start the integrator at (self.t, self.z): new derivative, no dense interval, and
        for a first start the initial step size. Raises SimulationError, whatever goes wrong."""
        self.t_old = self.z_old = self.F = None
        try:
            with np.errstate(all="ignore"):
                f = self._fun(self.z)
                if not np.all(np.isfinite(f)):
                    raise SimulationError(f"non-finite derivative at the start (t = {self.t:.9g} s): "
                                          f"the state {self.z.tolist()} is too large")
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
            raise SimulationError(f"initial step size {h0!r} at t = {self.t:.9g} s: the state "
                                  f"{z.tolist()} is too large (its norms overflow)")
        f1 = self._fun(z + h0 * f0)
        d2 = rms((f1 - f0) / scale) / h0
        h1 = max(1e-6, h0 * 1e-3) if (d1 <= 1e-15 and d2 <= 1e-15) else (0.01 / max(d1, d2)) ** (1 / 8)
        h = min(100 * h0, h1)
        if not 0.0 < h < math.inf:
            raise SimulationError(f"initial step size {h!r} at t = {self.t:.9g} s: the state "
                                  f"{z.tolist()} is too large")
        return h

    def _restart_at_time(self, reason: str):
        """Bring the integrator back to the communication time and restart it there."""
        if self.t != self.time:
            self.z = self._dense(self.time)
            self.t = self.time
        self.n_restarts += 1
        self._start()
        self.log(f"integrator restarted at t = {self.time:.9g} s ({reason})")

    def set_inputs(self, F_in: float, torque) -> None:
        torque = tuple(float(v) for v in torque)
        new = (float(F_in), torque)
        if new == self.inputs:
            return
        if not all(math.isfinite(v) for v in (new[0],) + torque):
            raise ParameterError("F_in/torque", new, "finite input values")
        old = self.inputs
        self.inputs = new
        zero = new[0] == 0.0 and not any(torque)
        self.Q = None if zero else self.column.generalized_input(new[0], torque).tolist()
        self._restart_at_time(f"inputs changed from F_in = {old[0]:g}, torque = {list(old[1])} "
                              f"to F_in = {new[0]:g}, torque = {list(torque)}")

    def set_parameters(self, changes: dict) -> None:
        """Change tunable parameters ({'F': 80.0, 'ci': 1.0}); validates (ParameterError) first."""
        params = self.params
        for name, value in changes.items():
            params = tunable_replace(params, name, value)
        if params == self.params:
            return
        old = self.params
        self._set_model(params)
        if self.Q is not None:
            self.Q = self.column.generalized_input(self.inputs[0], self.inputs[1]).tolist()
        diff = ", ".join(f"{k} = {old.flat()[k]:g} -> {v:g}" for k, v in params.flat().items()
                         if isinstance(v, float) and v != old.flat()[k])
        self._restart_at_time(f"tunable parameters changed: {diff}")

    # --- stepping ------------------------------------------------------------------------
    def _step(self):
        with np.errstate(all="ignore"):  # overflow shows as a non-finite error norm: the step is rejected
            self._step_impl()

    def _step_impl(self):
        t, z, f = self.t, self.z, self.f
        rtol, atol = self.rtol, self.atol
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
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
                for s, (arow, c) in enumerate(_A_ROWS, start=1):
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
                factor = _MAX_FACTOR if err == 0 else min(_MAX_FACTOR, _SAFETY * err ** _ERR_EXP)
                if rejected:
                    factor = min(1.0, factor)
                self.h_abs = h_abs * factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * err ** _ERR_EXP)
            rejected = True
            self.n_rejected += 1
        if not np.all(np.isfinite(z_new)):
            raise SimulationError(f"non-finite state at t = {t + h:.9g} s")
        # dense output on [t, t + h]
        try:
            for i, (arow, c) in enumerate(_X_ROWS):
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
        self.t, self.z, self.f = t + h, z_new, f_new
        self.n_steps += 1

    def _dense(self, t):
        if t == self.t:
            return self.z
        # y = z_old + x (F0 + (1-x) (F1 + x (F2 + (1-x) (F3 + ...)))) as weights of the rows F_i
        x = (t - self.t_old) / (self.t - self.t_old)
        y1 = 1.0 - x
        w = []
        c = 1.0
        for i in range(len(self.F)):
            c *= x if i % 2 == 0 else y1
            w.append(c)
        return self.z_old + np.array(w) @ self.F

    def advance(self, t_end: float) -> None:
        """Move the communication time to t_end (>= the current time); raises SimulationError."""
        t_end = float(t_end)
        if not t_end >= self.time:
            raise SimulationError(f"cannot go back in time from {self.time!r} to {t_end!r}")
        while self.t < t_end:
            self._step()
        self.time = t_end
        self._out = None

    def state_vector(self) -> np.ndarray:
        """z at the communication time."""
        return self._dense(self.time) if self.time != self.t else self.z.copy()

    def outputs(self) -> dict:
        """The outputs at the communication time (computed once per communication point)."""
        out = getattr(self, "_out", None)
        if out is None:
            try:
                out = self._out = self._eval(self.state_vector().tolist(), True)
            except (SingularConstraintError, NonFiniteStateError) as exc:
                raise SimulationError(str(exc)) from None
        return out

    def outputs_flat(self) -> list:
        """The outputs at the communication time as one list, in the order of OUTPUTS (per-bar ones
        expanded): what the FMU's getReal returns."""
        try:
            return self._eval(self.state_vector().tolist(), 2)
        except (SingularConstraintError, NonFiniteStateError) as exc:
            raise SimulationError(str(exc)) from None

    # --- snapshot ----------------------------------------------------------------------
    def get_state(self) -> StepperState:
        cp = lambda a: None if a is None else a.copy()  # noqa: E731
        return StepperState(self.params, None if self.Q is None else tuple(self.Q), self.inputs, self.t,
                            self.z.copy(), self.f.copy(), self.h_abs, self.t_old, cp(self.z_old), cp(self.F),
                            self.time, self.n_steps, self.n_rejected, self.n_restarts, self.rtol, self.atol)

    def set_state(self, st: StepperState) -> None:
        if st.params is not self.params and st.params != self.params:
            self._set_model(st.params)
        cp = lambda a: None if a is None else a.copy()  # noqa: E731
        self.Q = None if st.Q is None else list(st.Q)
        self.inputs = st.inputs
        self.t, self.z, self.f, self.h_abs = st.t, st.z.copy(), st.f.copy(), st.h_abs
        self.t_old, self.z_old, self.F = st.t_old, cp(st.z_old), cp(st.F)
        self.time, self.n_steps, self.n_rejected, self.n_restarts = st.time, st.n_steps, st.n_rejected, st.n_restarts
        self.rtol, self.atol = st.rtol, st.atol
        self._out = None


# --- the FMU interface: every variable, in value-reference order --------------------------------
@dataclass(frozen=True)
class FmuVariable:
    """One FMU variable (the slave registers these, fmu_build writes units and docs from them)."""

    name: str
    type: str  # "Real" or "Integer"
    causality: str  # parameter, input, output, local
    variability: str  # fixed, tunable, continuous, constant
    unit: str | None
    description: str
    start: float | int | None = None
    spec: ParameterSpec | None = None
    base: str = ""  # the name without index
    index: int | None = None  # bar index 1..N for per-bar variables


#: outputs: (name, unit, description, per bar)
OUTPUTS = (
    ("theta", "rad", "rotation of bar i from the straight configuration", True),
    ("omega", "rad/s", "rotation rate of bar i", True),
    ("X", "m", "position of the sliding block", False),
    ("Xdot", "m/s", "velocity of the sliding block (from the constraint)", False),
    ("p", "N", "reaction of the non-holonomic constraint (its Lagrange multiplier)", False),
    ("xL", "m", "x coordinate of the tip (the constrained end)", False),
    ("yL", "m", "y coordinate of the tip (the constrained end)", False),
    ("E_kin", "J", "kinetic energy", False),
    ("E_pot", "J", "potential energy (hinge springs and load)", False),
    ("E_diss", "J", "energy dissipated by the viscous sources since the start", False),
    ("W_in", "J", "work done by the inputs F_in and torque[i] since the start", False),
    ("constraint_residual", "m/s", "|a(q) . qdot|, the violation of the constraint (zero to rounding)", False),
)
#: inputs: (name, unit, description, per bar)
INPUTS = (
    ("F_in", "N", "force on the block added to the load (positive compresses the column)", False),
    ("torque", "N.m", "torque at hinge i, turning bar i against the bar before it (against the block at hinge 1)", True),
)


def _per_bar_text(text: str, i: int) -> str:
    import re

    return re.sub(r"\bi\b", str(i), text)


def model_variables(N: int, start_specs, inputs, outputs) -> list[FmuVariable]:
    """An FMU's variables for N bars in value-reference order: the physical parameters (from
    PARAMETER_SPECS: one source of truth), the FMU-only parameters ``start_specs``, the ``inputs``
    and ``outputs`` ((name, unit, description, per bar) rows), the structural N."""
    from .parameters import PARAMETER_SPECS, default_parameters

    defaults = default_parameters(N).flat()
    out: list[FmuVariable] = []
    for spec in [s for s in PARAMETER_SPECS if s.name != "N"] + list(start_specs):
        typ = "Real" if spec.kind == "real" else "Integer"
        names = [(f"{spec.name}[{i}]", i) for i in range(1, N + 1)] if spec.per_bar else [(spec.name, None)]
        for name, i in names:
            if name in defaults:
                v = defaults[name]
                start = spec.choices.index(v) + 1 if spec.kind == "choice" else v
            else:
                start = spec.default_for(N, i)
                start = float(start) if typ == "Real" else start
            desc = _per_bar_text(spec.description, i) if i else spec.description
            out.append(FmuVariable(name, typ, "parameter", "tunable" if spec.tunable else "fixed",
                                   spec.unit if typ == "Real" else None, f"{desc} (allowed: {spec.allowed})",
                                   start, spec, spec.name, i))
    for group, causality in ((inputs, "input"), (outputs, "output")):
        for base, unit, desc, per_bar in group:
            names = [(f"{base}[{i}]", i) for i in range(1, N + 1)] if per_bar else [(base, None)]
            for name, i in names:
                out.append(FmuVariable(name, "Real", causality, "continuous", unit,
                                       _per_bar_text(desc, i) if i else desc,
                                       0.0 if causality == "input" else None, None, base, i))
    out.append(FmuVariable("N", "Integer", "local", "constant", None,
                           "number of rigid bars (structural: fixed by the build, one FMU per N)", N, None, "N"))
    return out


def fmu_variables(N: int) -> list[FmuVariable]:
    """The NonholonomicColumn FMU's variables for N bars, parameters first."""
    return model_variables(N, START_SPECS, INPUTS, OUTPUTS)


# --- code generation: the equations of Column, unrolled for one N with the constants of one
# --- parameter set (FastColumn) inlined --------------------------------------------------------
def _lit(x: float) -> str:
    return repr(float(x))


def _sum(terms) -> str:
    terms = [t for t in terms if t]
    return "(" + " + ".join(terms) + ")" if terms else "0.0"


def _coef(c: float, expr: str) -> str:
    """c * expr as source, '' when c == 0."""
    if c == 0.0:
        return ""
    if c == 1.0:
        return expr
    return f"{_lit(c)} * {expr}"


def generate_core_source(fc: "FastColumn") -> str:
    N = fc.N
    r = range(N)
    L = []
    e = L.append
    e("def core(z, Q, want_p):")
    e("    " + ", ".join([f"th{j}" for j in r] + ["X"] + [f"w{j}" for j in r]) + f" = z[:{2 * N + 1}]")
    for j in r:
        e(f"    s{j} = sin(th{j}); c{j} = cos(th{j})")
    l = fc.l
    if fc.violin:
        sb, cb = fc.sinb, fc.cosb
        for j in range(N - 1):
            e(f"    cbt{j} = {_lit(cb)} * c{j} + {_lit(sb)} * s{j}")
            e(f"    a{j} = {_lit(l[j])} * ({_lit(sb)} * c{j} - {_lit(cb)} * s{j})")
        e(f"    a{N - 1} = ({_lit(fc.L)} - X) * {_lit(sb)} - {_sum([f'a{j}' for j in range(N - 1)])}")
        e(f"    aX = {_lit(cb)}")
    else:
        e(f"    sphi = s{N - 1} * {_lit(fc.cosb)} + c{N - 1} * {_lit(fc.sinb)}")
        e(f"    cphi = c{N - 1} * {_lit(fc.cosb)} - s{N - 1} * {_lit(fc.sinb)}")
        for j in r:
            e(f"    a{j} = {_lit(l[j])} * (sphi * c{j} - cphi * s{j})")
            e(f"    cpt{j} = cphi * c{j} + sphi * s{j}")
        e("    aX = cphi")
    e("    if not isfinite(aX):")
    e("        raise _overflow()")
    e(f"    if not abs(aX) >= 1e-9 * max(abs(aX), {', '.join(f'abs(a{j})' for j in r)}):")
    e("        raise _singular(aX, th%d)" % (N - 1))
    e(f"    Xd = -{_sum([f'a{j} * w{j}' for j in r])} / aX")
    e("    if not isfinite(Xd):")
    e("        raise _overflow()")
    if fc.violin:
        for j in range(N - 1):
            e(f"    ad{j} = -{_lit(l[j])} * cbt{j} * w{j}")
        e(f"    adq = {_sum([f'ad{j} * w{j}' for j in range(N - 1)])} + (-Xd * {_lit(fc.sinb)} - "
          f"{_sum([f'ad{j}' for j in range(N - 1)])}) * w{N - 1}")
    else:
        e(f"    adq = {_sum([f'{_lit(l[j])} * cpt{j} * (w{N - 1} - w{j}) * w{j}' for j in r])} - sphi * w{N - 1} * Xd")
    for j in r:
        for k in range(j + 1, N):
            e(f"    cd{j}_{k} = c{j} * c{k} + s{j} * s{k}; sd{j}_{k} = s{j} * c{k} - c{j} * s{k}")
    cd = lambda j, k: "1.0" if j == k else (f"cd{j}_{k}" if j < k else f"cd{k}_{j}")  # noqa: E731
    sd = lambda j, k: None if j == k else (f"sd{j}_{k}" if j < k else f"(-sd{k}_{j})")  # noqa: E731
    for j in r:
        e(f"    q{j} = w{j} * w{j}")
    mu, s, mu_c, s_c, rot_c = fc.mu, fc.s, fc.mu_c, fc.s_c, fc.rot_c
    for j in r:
        terms = []
        for k in r:
            if j == k:
                cst = mu_c[j][k] + rot_c[j][k]
                terms.append(_coef(cst, f"w{k}"))
            else:
                if mu_c[j][k] != 0.0:
                    terms.append(f"({_lit(mu_c[j][k])} * {cd(j, k)} + {_lit(rot_c[j][k])}) * w{k}")
                else:
                    terms.append(_coef(rot_c[j][k], f"w{k}"))
        terms.append(_coef(-s_c[j], f"s{j} * Xd"))
        e(f"    Cq{j} = {_sum(terms)}")
    e(f"    CqX = {_sum([_coef(-s_c[j], f's{j} * w{j}') for j in r] + [_coef(fc.Cxx, 'Xd')])}")
    e(f"    diss = {_sum([f'Cq{j} * w{j}' for j in r])} + CqX * Xd")
    k = fc.k
    for i in r:
        g = f"{_lit(k[i])} * (th{i} - th{i - 1})" if i else f"{_lit(k[i])} * th0"
        if i + 1 < N:
            g += f" - {_lit(k[i + 1])} * (th{i + 1} - th{i})"
        h = _sum([_coef(mu[i][j], f"{sd(i, j)} * q{j}") for j in r if j != i])
        e(f"    R{i} = -{h} - Cq{i} - ({g})")
    gX = f"{_lit(fc.K)} * (X - {_lit(fc.Delta)})" if fc.spring else f"(-{_lit(fc.F)})"
    e(f"    RX = {_sum([_coef(s[j], f'c{j} * q{j}') for j in r])} - CqX - {gX}")
    e("    if Q is not None:")
    for i in r:
        e(f"        R{i} += Q[{i}]")
    e(f"        RX += Q[{N}]")
    e(f"        power = {_sum([f'Q[{j}] * w{j}' for j in r])} + Q[{N}] * Xd")
    e("    else:")
    e("        power = 0.0")
    for j in r:
        e(f"    k{j} = a{j} / aX; m{j} = {_lit(-s[j])} * s{j}")
    e("    b = -adq / aX")
    Mxx = _lit(fc.Mxx)
    for j in r:
        for kk in range(j, N):
            base = f"{_lit(mu[j][kk])} * {cd(j, kk)}" if j != kk else _lit(mu[j][kk] + (fc.IrL if j == N - 1 else 0.0))
            e(f"    M{j}_{kk} = {base} - m{j} * k{kk} - k{j} * m{kk} + {Mxx} * k{j} * k{kk}")
        e(f"    r{j} = R{j} - m{j} * b - k{j} * RX + {Mxx} * k{j} * b")
    M = lambda j, kk: f"M{min(j, kk)}_{max(j, kk)}"  # noqa: E731
    if N == 1:
        e("    d0 = r0 / M0_0")
    elif N == 2:
        e("    det = M0_0 * M1_1 - M0_1 * M0_1")
        e("    d0 = (M1_1 * r0 - M0_1 * r1) / det; d1 = (M0_0 * r1 - M0_1 * r0) / det")
    else:
        e("    d = _solve_spd([" + ", ".join("[" + ", ".join(M(j, kk) for kk in r) + "]" for j in r) + "], ["
          + ", ".join(f"r{j}" for j in r) + "])")
        e("    " + ", ".join(f"d{j}" for j in r) + " = d")
    e("    if not want_p:")
    e(f"        return [{', '.join(f'w{j}' for j in r)}, Xd, {', '.join(f'd{j}' for j in r)}, diss, power]")
    e(f"    Xdd = b - {_sum([f'k{j} * d{j}' for j in r])}")
    e(f"    p = (RX - {_sum([f'm{j} * d{j}' for j in r])} - {Mxx} * Xdd) / aX")
    e(f"    res = abs({_sum([f'a{j} * w{j}' for j in r])} + aX * Xd)")
    ek = [f"{_lit(mu[j][kk] * (1 if j == kk else 2))} * {cd(j, kk)} * w{j} * w{kk}" for j in r for kk in range(j, N)]
    ek.append(f"{_lit(fc.IrL)} * w{N - 1} * w{N - 1}")
    ek.append(f"2.0 * Xd * {_sum([f'm{j} * w{j}' for j in r])}")
    ek.append(f"{Mxx} * Xd * Xd")
    e(f"    ek = 0.5 * {_sum(ek)}")
    ep = [f"{_lit(0.5 * k[i])} * (th{i} - th{i - 1}) ** 2" if i else f"{_lit(0.5 * k[0])} * th0 ** 2" for i in r]
    e(f"    ep = {_sum(ep)} + " + (f"{_lit(0.5 * fc.K)} * (X - {_lit(fc.Delta)}) ** 2" if fc.spring
                                    else f"(-{_lit(fc.F)}) * X"))
    e("    if want_p == 2:")
    e(f"        return [{', '.join(f'th{j}' for j in r)}, {', '.join(f'w{j}' for j in r)}, X, Xd, p, "
      f"X + {_sum([f'{_lit(l[j])} * c{j}' for j in r])}, {_sum([f'{_lit(l[j])} * s{j}' for j in r])}, "
      f"ek, ep, z[{2 * N + 1}], z[{2 * N + 2}], res]")
    e(f"    return {{'theta': [{', '.join(f'th{j}' for j in r)}], 'omega': [{', '.join(f'w{j}' for j in r)}], "
      f"'X': X, 'Xdot': Xd, 'p': p, 'xL': X + {_sum([f'{_lit(l[j])} * c{j}' for j in r])}, "
      f"'yL': {_sum([f'{_lit(l[j])} * s{j}' for j in r])}, 'E_kin': ek, 'E_pot': ep, "
      f"'E_diss': z[{2 * N + 1}], 'W_in': z[{2 * N + 2}], 'dissipation': diss, 'power_in': power, "
      f"'constraint_residual': res}}")
    return "\n".join(L) + "\n"


def _singular(aX, thN):
    return SingularConstraintError(
        f"the constraint cannot be solved for Xdot: a_X = {aX:.3g} (theta_N + beta0 at +-pi/2; theta_N = {thN:.6g})")


def _overflow():
    return NonFiniteStateError("non-finite state (overflow)")


def compile_core(fc: "FastColumn"):
    """The generated core of ``fc`` as a function core(z, Q, want_p): dz/dt (want_p false), the
    output dict (true) or the flat output list in the order of OUTPUTS (2). Raises
    SingularConstraintError where a_X vanishes, NonFiniteStateError for a non-finite state."""
    namespace = {"sin": math.sin, "cos": math.cos, "isfinite": math.isfinite, "_solve_spd": _solve_spd,
                 "_singular": _singular, "_overflow": _overflow}
    exec(compile(generate_core_source(fc), f"<nhfmu generated core N={fc.N}>", "exec"), namespace)
    return namespace["core"]
