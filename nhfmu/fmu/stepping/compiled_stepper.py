"""The column FMU's stepper on the compiled core: the native FMU's C core
(``nhfmu/fmu/core/column_core.[ch]``: the same sources, so one physics and one DOP853) through
ctypes: one call per communication step to advance, one per output request to fill the output
buffer.

``nhfmu.fmu.building.pythonfmu`` compiles the core into the FMU's resources
(``libnhfmu_core_N{N}.so``) when a C compiler is there and names it in ``nhfmu_build.json``;
without one (or where the library does not load) the FMU steps the reference ``nhfmu.physics``
through scipy (``nhfmu.fmu.stepping.reference_stepper.ReferenceSimulation``, the same interface).
The two agree to the integration tolerance; their FMU states differ: a state saved by one loads
only into the other kind of stepper's FMU with a refusal
(``nhfmu.fmu.stepping.restarts.foreign_state_message``).

The messages (refusals, failures, restarts) are the core's own texts, which match those of the
other paths (``nhfmu.fmu.stepping.restarts``; checked side by side by the tests); the restart lines
are written here with those functions.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import weakref
from dataclasses import dataclass

from ...errors import SimulationError
from ...physics.dynamics import DEFAULT_OMEGA0
from ...physics.parameters import Parameters, with_tunables
from ..variables import OUTPUTS, stability_variables
from .restarts import (
    foreign_state_message,
    inputs_change,
    new_inputs,
    parameters_change,
    restart_message,
)

#: the size of the core's message buffers (NH_MESSAGE_SIZE of nh_common.h)
MESSAGE_SIZE = 16384
_OK = 0  # NH_OK of nh_common.h
#: the stability outputs in the order nh_column_stability_outputs writes them
STABILITY_NAMES = tuple(v.name for v in stability_variables())


class CoreLibrary:
    """The simulation functions of one core library (``nhfmu.fmu.building.compiler``'s build)
    for N bars, through ctypes."""

    def __init__(self, path: str, N: int):
        self.path, self.N = path, N
        lib = ctypes.CDLL(path)
        vp, d, sz, i = ctypes.c_void_p, ctypes.c_double, ctypes.c_size_t, ctypes.c_int
        signatures = {
            "nh_simulation_create": (vp, [vp, vp, vp, d, d, d, vp, vp, ctypes.c_char_p, sz]),
            "nh_simulation_free": (None, [vp]),
            "nh_simulation_column": (vp, [vp]),
            "nh_simulation_set_inputs": (i, [vp, d, vp]),
            "nh_simulation_set_parameters": (i, [vp, vp]),
            "nh_simulation_advance": (i, [vp, d]),
            "nh_simulation_state_vector": (None, [vp, vp]),
            "nh_simulation_outputs": (i, [vp, vp, vp]),
            "nh_simulation_counters": (None, [vp, vp]),
            "nh_simulation_message": (ctypes.c_char_p, [vp]),
            "nh_simulation_state_size": (sz, []),
            "nh_simulation_get_state": (None, [vp, vp]),
            "nh_simulation_set_state": (i, [vp, ctypes.c_char_p, sz]),
        }
        for name, (restype, argtypes) in signatures.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = restype, argtypes
            setattr(self, name[len("nh_simulation_") :], fn)
        # the stability outputs (column_stability.h) of the simulation's column
        stability = {
            "nh_column_stability_outputs": (i, [vp, d, vp, ctypes.c_bool, vp]),
            "nh_stability_depends_on_X": (ctypes.c_bool, [vp]),
        }
        for name, (restype, argtypes) in stability.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = restype, argtypes
            setattr(self, name[len("nh_") :], fn)
        self.state_bytes = self.state_size()
        self.lib = lib


class CriticalLoads(ctypes.Structure):
    """NhCriticalLoads of column_stability.h: the critical loads of one parameter set."""

    _fields_ = [
        ("computed", ctypes.c_bool),
        ("has_flutter", ctypes.c_bool),
        ("has_divergence", ctypes.c_bool),
        ("flutter", ctypes.c_double),
        ("divergence", ctypes.c_double),
        ("searched_to", ctypes.c_double),
        ("evaluations", ctypes.c_int),
    ]


#: sha256 of a library file -> its CoreLibrary: each distinct core is loaded once per process,
#: however many extracted copies of the FMU a host makes (fmpy.simulate_fmu extracts one per call)
_LOADED: dict[str, CoreLibrary] = {}


def load_core(path: str, N: int) -> CoreLibrary:
    """The compiled core at ``path`` (raises OSError when it cannot be loaded)."""
    with open(path, "rb") as fh:
        key = hashlib.sha256(fh.read()).hexdigest()
    core = _LOADED.get(key)
    if core is None:
        core = _LOADED[key] = CoreLibrary(os.path.abspath(path), N)
    return core


@dataclass
class CompiledState:
    """A snapshot of a CompiledSimulation (get/set FMU state): the core's bytes (parameters,
    inputs, communication time, the whole integrator) and their Python side."""

    params: Parameters
    inputs: tuple
    time: float
    core: bytes

    engine = "the compiled core"


class CompiledSimulation:
    """The column advanced over communication steps on the compiled core (see the module
    docstring): ``advance``, ``outputs_flat``, ``set_inputs`` / ``set_parameters``,
    ``get_state`` / ``set_state``."""

    engine = "the compiled core"

    def __init__(
        self,
        core: CoreLibrary,
        params: Parameters,
        theta0=None,
        omega0=None,
        X0: float = 0.0,
        rtol: float = 1e-8,
        t0: float = 0.0,
        log=None,
    ):
        N = self.N = params.N
        if N != core.N:
            raise SimulationError(f"the compiled core {core.path} is for N = {core.N}, not {N}")
        self.core = core
        self.log = log or (lambda msg: None)
        theta = [0.0] * N if theta0 is None else [float(v) for v in theta0]
        omega = [DEFAULT_OMEGA0] * N if omega0 is None else [float(v) for v in omega0]
        message = ctypes.create_string_buffer(MESSAGE_SIZE)
        handle = core.create(
            _doubles(_coded(params)),
            _doubles(theta),
            _doubles(omega),
            float(X0),
            float(rtol),
            float(t0),
            None,
            None,
            message,
            MESSAGE_SIZE,
        )
        if not handle:
            raise SimulationError(message.value.decode())
        self._handle = ctypes.c_void_p(handle)
        weakref.finalize(self, core.free, self._handle)  # no reference to self: no cycle
        self.params = params
        self.inputs = (0.0, (0.0,) * N)
        self.time = float(t0)
        self._out = (ctypes.c_double * _output_count(N))()
        self._out_view = memoryview(self._out).cast("B").cast("d")
        self._stability = (ctypes.c_double * len(STABILITY_NAMES))()
        self._stability_key = None  # what the values in _stability were computed for
        self._critical = CriticalLoads()
        self._critical_params = None  # the parameters _critical was searched for

    def _failure(self) -> SimulationError:
        return SimulationError(self.core.message(self._handle).decode())

    # --- inputs and tunables -------------------------------------------------------------------
    def set_inputs(self, F_in: float, torque) -> None:
        new = new_inputs(self.inputs, F_in, torque)
        if new is None:
            return
        old, self.inputs = self.inputs, new
        if self.core.set_inputs(self._handle, new[0], _doubles(new[1])) != _OK:
            raise self._failure()
        self.log(restart_message(self.time, inputs_change(old, new)))

    def set_parameters(self, changes: dict) -> None:
        """Change tunable parameters ({'F': 80.0, 'ci': 1.0}); validates (ParameterError) first."""
        params = with_tunables(self.params, changes)
        if params == self.params:
            return
        old, self.params = self.params, params
        # the values passed Parameters' checks, which are the core's: it can only fail to restart
        if self.core.set_parameters(self._handle, _doubles(_coded(params))) != _OK:
            raise self._failure()
        self.log(restart_message(self.time, parameters_change(old, params)))

    # --- stepping and values -------------------------------------------------------------------
    def advance(self, t_end: float) -> None:
        """Move the communication time to t_end (>= the current time); raises SimulationError."""
        if self.core.advance(self._handle, t_end) != _OK:
            raise self._failure()
        self.time = t_end

    def outputs_flat(self) -> list:
        """The outputs at the communication time in the order of OUTPUTS (per-bar ones expanded)."""
        if self.core.outputs(self._handle, self._out, None) != _OK:
            raise self._failure()
        return self._out_view.tolist()

    def stability_outputs(self) -> list:
        """The stability outputs (``nhfmu.fmu.variables.stability_variables``' order, the flags 0
        or 1) of the parameters in effect at the current X, as the native FMU gives them
        (nh_column_stability_outputs); cached until a parameter changes or, where the
        equilibrium depends on it, X moves; the critical loads' search runs once per parameter
        set (a moved X keeps them)."""
        column = self.core.column(self._handle)
        X = self.state_vector()[self.N]
        key = (self.params, X if self.core.stability_depends_on_X(column) else None)
        if key != self._stability_key:
            known = self._critical_params == self.params
            status = self.core.column_stability_outputs(
                column, X, ctypes.byref(self._critical), known, self._stability
            )
            if status != _OK:
                raise SimulationError("the stability outputs cannot be computed: out of memory")
            self._critical_params = self.params
            self._stability_key = key
        return list(self._stability)

    def state_vector(self) -> list:
        """z = [theta, X, omega, E_diss, W_in] at the communication time."""
        z = (ctypes.c_double * (2 * self.N + 3))()
        self.core.state_vector(self._handle, z)
        return list(z)

    @property
    def counters(self) -> tuple[int, int, int]:
        """(accepted steps, rejected steps, restarts) so far."""
        counts = (ctypes.c_ulong * 3)()
        self.core.counters(self._handle, counts)
        return tuple(counts)

    # --- snapshot ------------------------------------------------------------------------------
    def get_state(self) -> CompiledState:
        buffer = ctypes.create_string_buffer(self.core.state_bytes)
        self.core.get_state(self._handle, buffer)
        return CompiledState(self.params, self.inputs, self.time, buffer.raw)

    def set_state(self, st: CompiledState) -> None:
        if not isinstance(st, CompiledState):
            raise SimulationError(foreign_state_message(st, self))
        if self.core.set_state(self._handle, st.core, len(st.core)) != _OK:
            raise self._failure()
        self.params, self.inputs, self.time = st.params, st.inputs, st.time


def _coded(params: Parameters) -> list:
    """The parameter values in value-reference order, choices as their codes (the core's array)."""
    return list(params.coded().values())


def _doubles(values) -> ctypes.Array:
    return (ctypes.c_double * len(values))(*values)


def _output_count(N: int) -> int:
    return sum(N if per_bar else 1 for _, _, _, per_bar in OUTPUTS)


__all__ = ["CompiledSimulation", "CompiledState", "CoreLibrary", "CriticalLoads", "load_core"]
