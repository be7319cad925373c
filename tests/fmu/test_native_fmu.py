"""The native NonholonomicColumn FMU (issue 10): its C physics against nhfmu.physics.model.Column
function by function, its exact Jacobian, and the FMU itself against the pythonfmu FMU (accuracy,
interfaces, states, bad input, portability).

The C physics and core are compiled once per session into ctypes libraries (N = 1..8), the native
FMUs for N = 2 and 3 once per session; the pythonfmu FMUs come from tests/conftest.py."""

from __future__ import annotations

import contextlib
import ctypes
import importlib.util
import math
import re
import shutil
import subprocess
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from nhfmu.errors import ParameterError
from nhfmu.fmu.building.compiler import build_core_library, sanitizing
from nhfmu.fmu.core.integrator import ATOL_RATIO, MAX_STEPS
from nhfmu.fmu.model_description import fmi_headers
from nhfmu.fmu.native.builder import build_native_fmu, dependencies
from nhfmu.fmu.variables import (
    EVENT_INDICATORS,
    OUTPUTS,
    START,
    fmu_variables,
    native_variables,
    stability_variables,
    state_names,
)
from nhfmu.linear.statespace import linearization
from nhfmu.physics.dynamics import integrate
from nhfmu.physics.model import Column
from nhfmu.physics.parameters import Parameters, default_parameters

from .. import tolerances
from ..conftest import shared
from .conftest import (
    NOT_UNDER_SANITIZERS,
    assert_huge_load_from_the_start_is_refused,
    compile_c_host,
)

BARS = range(1, 9)
HERE = Path(__file__).resolve().parent


# --- the core library through ctypes --------------------------------------------------------------
class Dual(ctypes.Structure):
    _fields_ = [("v", ctypes.c_double), ("d", ctypes.c_double)]


class Text(ctypes.Structure):
    _fields_ = [("buffer", ctypes.c_char_p), ("size", ctypes.c_size_t), ("length", ctypes.c_size_t)]


DUAL = np.dtype([("v", float), ("d", float)])


def _ptr(array):
    return None if array is None else array.ctypes.data_as(ctypes.c_void_p)


class Core:
    """The physics and the core of one N (libnhfmu_core_N{N}.so)."""

    def __init__(self, path: Path, N: int):
        self.N = N
        lib = self.lib = ctypes.CDLL(str(path))
        vp, d, sz = ctypes.c_void_p, ctypes.c_double, ctypes.c_size_t
        signatures = {
            "nh_column_create": (vp, [vp, ctypes.c_char_p, sz]),
            "nh_column_free": (None, [vp]),
            "nh_column_constants": (vp, [vp]),
            "nh_column_message": (ctypes.c_char_p, [vp]),
            "nh_column_set_inputs": (ctypes.c_int, [vp, d, vp]),
            "nh_column_directional_derivative": (ctypes.c_int, [vp, vp, vp, d, vp, vp, vp]),
            "column_mass_matrix_real": (None, [vp, vp, vp]),
            "column_generalized_input": (None, [d, vp, vp]),
            "column_constraint_vector_real": (None, [vp, vp, vp]),
            "column_constraint_rate_real": (d, [vp, vp, vp]),
            "column_damping_force_real": (None, [vp, vp, vp, vp]),
            "column_lagrange_rhs_real": (None, [vp, vp, vp, vp, vp]),
            "column_block_velocity_real": (ctypes.c_int, [vp, vp, vp, vp, vp]),
            "column_accelerations_real": (ctypes.c_int, [vp, vp, vp, vp, vp, vp, vp, vp]),
            "column_evaluate_real": (ctypes.c_int, [vp, vp, vp, vp, vp, vp, vp]),
            "column_evaluate_dual": (ctypes.c_int, [vp, vp, vp, vp, vp, vp, vp]),
            "nh_simulation_create": (vp, [vp, vp, vp, d, d, d, vp, vp, ctypes.c_char_p, sz]),
            "nh_simulation_free": (None, [vp]),
            "nh_simulation_advance": (ctypes.c_int, [vp, d]),
            "nh_simulation_set_inputs": (ctypes.c_int, [vp, d, vp]),
            "nh_simulation_set_parameters": (ctypes.c_int, [vp, vp]),
            "nh_simulation_state_vector": (None, [vp, vp]),
            "nh_simulation_counters": (None, [vp, vp]),
            "nh_simulation_message": (ctypes.c_char_p, [vp]),
        }
        for name, (restype, argtypes) in signatures.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = restype, argtypes
        self.workspace = np.zeros(4 * (N + 2) ** 2)  # room for the dual workspace too

    def column(self, params):
        """(handle, constants) of a parameter set, or raises ParameterError with the C message."""
        values = np.array(self._values(params), dtype=float)
        message = ctypes.create_string_buffer(16384)
        handle = self.lib.nh_column_create(_ptr(values), message, len(message))
        if not handle:
            raise ParameterError("(C)", None, message.value.decode())
        return handle, self.lib.nh_column_constants(handle)

    @staticmethod
    def _values(params):
        flat = params.flat()
        flat.pop("N")
        codes = {"skate": 1, "violin": 2, "dead": 1, "spring": 2}
        return [codes[v] if isinstance(v, str) else v for v in flat.values()]


def _text():
    buffer = ctypes.create_string_buffer(16384)
    return Text(ctypes.cast(buffer, ctypes.c_char_p), len(buffer), 0), buffer


@pytest.fixture(scope="session")
def cores(tmp_path_factory):
    folder = tmp_path_factory.mktemp("native_core")
    with ThreadPoolExecutor(2) as pool:
        paths = list(pool.map(lambda N: build_core_library(N, folder), BARS))
    return {N: Core(path, N) for N, path in zip(BARS, paths, strict=True)}


def random_case(N: int, constraint: str, loading: str, beta0: float, seed) -> Parameters:
    """Non-uniform bars, every damping source on, a block mass, the given constraint and loading."""
    rng = np.random.default_rng(seed)
    l = rng.uniform(0.2, 1.0, N)
    return default_parameters(N).replace(
        {
            "l": l.tolist(),
            "m": rng.uniform(0.1, 1.0, N).tolist(),
            "d": (l * rng.uniform(0.1, 0.9, N)).tolist(),
            "k": rng.uniform(0.5, 50.0, N).tolist(),
            "MX": 0.3,
            "ML": float(rng.uniform(0.5, 5.0)),
            "IrL": float(rng.uniform(0.1, 3.0)),
            "ce": 0.7,
            "ci": 1.1,
            "ctL": 0.4,
            "crL": 0.2,
            "constraint": constraint,
            "loading": loading,
            "beta0": beta0,
            "F": float(rng.uniform(-20, 60)),
            "K": 30.0,
            "Delta": 0.1,
        }
    )


def _close(got, ref, rel=1e-12, terms=0.0):
    """|got - ref| <= rel max(max|ref|, terms): ``terms`` the size of the terms a quantity sums
    where it can vanish by cancellation (the skate's Xdot for N = 1 and beta0 = 0: a_1 = l_1
    sin(beta0) = 0 in exact arithmetic, ~1e-20 where the C's FMAs keep the products' low bits)"""
    got, ref = np.asarray(got), np.asarray(ref)
    assert np.abs(got - ref).max() <= rel * max(np.abs(ref).max(), terms), (got, ref)


CASES = [
    (N, c, ld, b)
    for N in BARS
    for c in ("skate", "violin")
    for ld in ("dead", "spring")
    for b in (0.0, 0.3)
]


@pytest.mark.parametrize("N, constraint, loading, beta0", CASES)
def test_c_physics_matches_column(cores, N, constraint, loading, beta0):
    """Every function of column_physics.h against nhfmu.physics.model.Column on random states with
    random inputs, to 1e-12 relative: M, C qdot, a(q), qdot^T G qdot, R, Xdot, qddot and p, the
    state derivative with the dissipated and input powers, the outputs (tip, energies, residual)."""
    core = cores[N]
    lib = core.lib
    params = random_case(
        N, constraint, loading, beta0, [N, len(constraint), len(loading), int(10 * beta0)]
    )
    column = Column(params)
    handle, cc = core.column(params)
    rng = np.random.default_rng(N)
    try:
        for _ in range(3):
            q = rng.normal(size=N + 1) * 0.6
            omega = rng.normal(size=N) * 0.8
            F_in, torque = float(rng.normal()), rng.normal(size=N)
            Q = column.generalized_input(F_in, torque)
            Xd = column.block_velocity(q, omega)
            qdot = np.append(omega, Xd)

            out = np.empty(N + 1)
            lib.column_generalized_input(F_in, _ptr(torque), _ptr(out))
            assert np.array_equal(out, Q)
            M = np.empty((N + 1, N + 1))
            lib.column_mass_matrix_real(cc, _ptr(q), _ptr(M))
            _close(M, column.inertia.matrix(q[:N]))
            lib.column_constraint_vector_real(cc, _ptr(q), _ptr(out))
            _close(out, column.constraint_vector(q))
            # the sums' terms: a bar's length times a rate (Xdot), times a rate squared (a-dot)
            terms = sum(params.l) * np.abs(qdot).max()
            _close(
                lib.column_constraint_rate_real(cc, _ptr(q), _ptr(qdot)),
                qdot @ column.constraint_gradient(q) @ qdot,
                terms=terms * np.abs(qdot).max(),
            )
            lib.column_damping_force_real(cc, _ptr(q), _ptr(qdot), _ptr(out))
            _close(out, column.damping.matrix(q[:N]) @ qdot)
            lib.column_lagrange_rhs_real(cc, _ptr(q), _ptr(qdot), _ptr(Q), _ptr(out))
            _close(out, column.lagrange_rhs(q, qdot, Q))
            xd = np.zeros(1)
            assert lib.column_block_velocity_real(cc, _ptr(q), _ptr(omega), _ptr(xd), None) == 0
            _close(xd, [Xd], terms=terms)
            p = np.zeros(1)
            assert (
                lib.column_accelerations_real(
                    cc, _ptr(q), _ptr(qdot), _ptr(Q), _ptr(out), _ptr(p), _ptr(core.workspace), None
                )
                == 0
            )
            qddot_ref, p_ref = column.accelerations(q, qdot, Q)
            _close(out, qddot_ref)
            _close(p, [p_ref])

            z = np.concatenate([q, omega, [1.25, -0.5]])
            dz, outputs = np.empty(2 * N + 3), np.empty(2 * N + 10)
            assert (
                lib.column_evaluate_real(
                    cc, _ptr(z), _ptr(Q), _ptr(dz), _ptr(outputs), _ptr(core.workspace), None
                )
                == 0
            )
            _close(dz[: 2 * N + 1], column.state_derivative(z[: 2 * N + 1], Q))
            dissipation = column.dissipation_power(q, qdot)
            assert dissipation > 0.0
            _close(dz[2 * N + 1], dissipation)
            _close(dz[2 * N + 2], Q @ qdot)
            obs = column.observe(z[: 2 * N + 1], Q)
            expected = {
                "theta": q[:N],
                "omega": omega,
                "X": q[N],
                "Xdot": Xd,
                "p": obs["p"],
                "xL": obs["xL"],
                "yL": obs["yL"],
                "E_kin": obs["E_kin"],
                "E_pot": obs["E_pot"],
                "E_diss": 1.25,
                "W_in": -0.5,
            }
            position = 0
            for base, _, _, per_bar in OUTPUTS:
                width = N if per_bar else 1
                if base == "constraint_residual":
                    assert abs(outputs[position]) < 1e-14
                else:
                    _close(
                        outputs[position : position + width],
                        np.atleast_1d(expected[base]),
                        terms=terms if base == "Xdot" else 0.0,
                    )
                position += width
            # no inputs: exactly no input power
            assert (
                lib.column_evaluate_real(
                    cc, _ptr(z), None, _ptr(dz), None, _ptr(core.workspace), None
                )
                == 0
            )
            assert dz[2 * N + 2] == 0.0
            _close(dz[: 2 * N + 1], column.state_derivative(z[: 2 * N + 1]))
    finally:
        lib.nh_column_free(handle)


def _python_field(column, z, u):
    """[dz/dt, outputs] of the Python model at state z and inputs u = [F_in, torque]: complex-safe,
    for the complex-step derivative."""
    N = column.N
    from nhfmu.linear.statespace import input_matrix

    Q = input_matrix(column) @ np.concatenate([u[1:], u[:1]])
    y = z[: 2 * N + 1]
    dy = column.state_derivative(y, Q)
    qdot = dy[: N + 1]
    obs = column.observe(y, Q)
    field = np.concatenate([dy, [column.dissipation_power(y[: N + 1], qdot), Q @ qdot]])
    outputs = np.concatenate(
        [
            y[:N],
            y[N + 1 :],
            [
                y[N],
                qdot[N],
                obs["p"],
                obs["xL"],
                obs["yL"],
                obs["E_kin"],
                obs["E_pot"],
                z[2 * N + 1],
                z[2 * N + 2],
                0.0,
            ],
        ]
    )
    return np.concatenate([field, outputs])


@pytest.mark.parametrize(
    "N, constraint, loading, beta0", [c for c in CASES if c[3] != 0.0 or c[0] in (1, 2)]
)
def test_dual_jacobian_matches_complex_step(cores, N, constraint, loading, beta0):
    """The dual-number derivatives of the state derivative and of the outputs, along every state
    and input, against the complex-step derivative of the Python model (both exact to rounding)."""
    core = cores[N]
    params = random_case(N, constraint, loading, beta0, [7, N, len(constraint), len(loading)])
    column = Column(params)
    handle, _ = core.column(params)
    rng = np.random.default_rng([N, 99])
    nz, nout = 2 * N + 3, 2 * N + 10
    try:
        for _ in range(2):
            z = np.concatenate([rng.normal(size=N + 1) * 0.6, rng.normal(size=N) * 0.8, [0.3, 0.2]])
            u = rng.normal(size=N + 1)
            core.lib.nh_column_set_inputs(handle, u[0], _ptr(u[1:].copy()))
            worst = 0.0
            for j in range(nz + N + 1):
                seed = np.zeros(nz + N + 1)
                seed[j] = 1.0
                h = 1e-30
                ref = _python_field(column, z + 1j * h * seed[:nz], u + 1j * h * seed[nz:]).imag / h
                got_dz, got_out = np.empty(nz), np.empty(nout)
                torque_seed = seed[nz + 1 :].copy()
                assert (
                    core.lib.nh_column_directional_derivative(
                        handle,
                        _ptr(z),
                        _ptr(seed[:nz].copy()),
                        seed[nz],
                        _ptr(torque_seed),
                        _ptr(got_dz),
                        _ptr(got_out),
                    )
                    == 0
                )
                got = np.concatenate([got_dz, got_out])
                scale = max(np.abs(ref).max(), 1.0)
                worst = max(worst, np.abs(got - ref).max() / scale)
            assert worst < 1e-11, worst
    finally:
        core.lib.nh_column_free(handle)


# --- the FMUs -------------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory, native_builds):
    """The native FMUs for N = 2 (conftest's) and 3, built once."""
    return {2: native_builds[2], 3: build_native_fmu(3, tmp_path_factory.mktemp("native_fmus"))}


@pytest.fixture(scope="session")
def native(request, native_fmus):
    """The N = 2 FMU; parametrized indirectly (``BY_BOTH_COMPILERS``), also its twin whose
    binary zig's cross-compiler built for this machine (x86_64-linux-gnu.2.17)."""
    if getattr(request, "param", "system") == "system":
        return native_fmus[2]
    return request.getfixturevalue("zig_native_fmu")


@pytest.fixture(scope="session")
def zig_native_fmu(tmp_path_factory):
    """The N = 2 FMU whose binary zig's cross-compiler built for this machine, once a session
    (a zig build: 12 to 19 s)."""
    return shared(
        tmp_path_factory,
        "zig_native",
        lambda folder: build_native_fmu(2, folder, host_compiler="zig"),
    )


#: a test run on the system compiler's binary and on zig's: the cross toolchain passes it too
BY_BOTH_COMPILERS = pytest.mark.parametrize(
    "native",
    [
        "system",
        pytest.param(
            "zig",
            marks=[
                pytest.mark.cross,
                pytest.mark.skipif(
                    importlib.util.find_spec("ziglang") is None,
                    reason='the cross extra: pip install "nhfmu[cross]"',
                ),
            ],
        ),
    ],
    indirect=True,
)


_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p


class Instance:
    """One FMU instance through fmpy's low-level classes (Co-Simulation or Model Exchange), with its
    log messages and the statuses of the calls made through ``call`` collected."""

    def __init__(self, fmu_path, name="instance", unzip=None, interface="CoSimulation"):
        self.md = read_model_description(str(fmu_path))
        self.unzip = unzip or extract(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []

        def log(env, instance, status, category, message):
            self.messages.append((status, (category or b"").decode(), message.decode()))

        self._log = fmi2CallbackLoggerTYPE(log)
        cb = fmi2CallbackFunctions()
        cb.logger = self._log
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        self._cb = cb
        self.me = interface == "ModelExchange"
        kind = FMU2Model if self.me else FMU2Slave
        info = self.md.modelExchange if self.me else self.md.coSimulation
        self.fmu = kind(
            guid=self.md.guid,
            unzipDirectory=self.unzip,
            modelIdentifier=info.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=cb, loggingOn=True)
        self.time = 0.0
        self.statuses: list[int] = []

    def initialize(self, start=None, integers=None):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in (start or {}).items():
            self.fmu.setReal([self.vr[name]], [value])
        for name, value in (integers or {}).items():
            self.fmu.setInteger([self.vr[name]], [value])
        self.fmu.exitInitializationMode()
        if self.me:
            self.fmu.enterContinuousTimeMode()
        self.time = 0.0
        return self

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, **values):
        names = list(values)
        self.fmu.setReal([self.vr[n] for n in names], [values[n] for n in names])

    def step(self, h, n=1, record=None):
        rows = []
        for _ in range(n):
            self.fmu.doStep(self.time, h)
            self.time += h
            if record:
                rows.append(self.get(*record))
        return rows

    def call(self, function, *args):
        """Call an fmi2 function of the FMU, recording its status instead of raising."""
        try:
            getattr(self.fmu, function)(*args)
            self.statuses.append(0)
        except FMICallException as exc:
            self.statuses.append(exc.status)

    def problems(self):
        """The messages of status Warning and worse, as (status, text)."""
        return [(s, m) for s, _, m in self.messages if s > 0]

    def text(self):
        return "\n".join(m for _, _, m in self.messages)

    def close(self):
        with contextlib.suppress(FMICallException):  # an instance that never initialized
            self.fmu.terminate()
        self.fmu.freeInstance()


def _root(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


# --- the modelDescription -------------------------------------------------------------------------
@pytest.mark.parametrize("N", [2, 3])
def test_validate_fmu_reports_no_problems(native_fmus, N):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native_fmus[N])) == []


def test_same_interface_as_the_pythonfmu_fmu(native_fmus, fmu_path, fmu_column_n3):
    """Every variable of the pythonfmu FMU, attribute by attribute (value reference, type,
    causality, variability, initial, unit, min, max, start, description); the native FMU adds only
    the state derivatives der(x) of the Model Exchange states, each pointing at its state."""
    for N, python_fmu in ((2, fmu_path), (3, fmu_column_n3)):
        ours, theirs = _root(native_fmus[N]), _root(python_fmu)
        assert ours.get("description") == theirs.get("description")
        assert ours.find("DefaultExperiment").attrib == theirs.find("DefaultExperiment").attrib
        assert [c.attrib for c in ours.find("LogCategories")] == [
            c.attrib for c in theirs.find("LogCategories")
        ]
        mine = ours.find("ModelVariables").findall("ScalarVariable")
        reference = theirs.find("ModelVariables").findall("ScalarVariable")
        starts = {v.name: v.start for v in fmu_variables(N)}
        for a, b in zip(mine[: len(reference)], reference, strict=True):
            assert a.attrib == b.attrib, b.get("name")
            (ta,), (tb,) = list(a), list(b)
            assert ta.tag == tb.tag, b.get("name")
            for key in ("unit", "min", "max"):
                assert ta.get(key) == tb.get(key), (b.get("name"), key)
            if tb.get("start") is None:
                assert ta.get("start") is None
            elif (
                tb.tag == "Real"
            ):  # pythonfmu writes 16 digits (d[1] = 1/6: ...667); here the exact float
                assert float(ta.get("start")) == starts[b.get("name")]
                assert f"{float(ta.get('start')):.16g}" == tb.get("start"), b.get("name")
            else:
                assert ta.get("start") == tb.get("start"), b.get("name")
        # the stability outputs last of both (the attributes compared above)
        stability = [v.name for v in stability_variables()]
        assert [sv.get("name") for sv in reference[-len(stability) :]] == stability
        indicators = [name for name, _, _ in EVENT_INDICATORS]
        extra = mine[len(reference) : len(mine) - len(indicators)]
        assert [sv.get("name") for sv in mine[len(mine) - len(indicators) :]] == indicators
        states = state_names(N)
        assert [sv.get("name") for sv in extra] == [f"der({s})" for s in states]
        names = [sv.get("name") for sv in mine]
        for sv, state in zip(extra, states, strict=True):
            assert (sv.get("causality"), sv.get("variability")) == ("local", "continuous")
            assert names[int(sv.find("Real").get("derivative")) - 1] == state
        assert [sv.find("Real").get("unit") for sv in extra] == (
            ["rad/s"] * N + ["m/s"] + ["rad/s2"] * N + ["W", "W"]
        )
        for tag in ("ModelExchange", "CoSimulation"):
            interface = ours.find(tag)
            assert interface.get("modelIdentifier") == f"NonholonomicColumnNative_N{N}"
            for flag in (
                "canGetAndSetFMUstate",
                "canSerializeFMUstate",
                "providesDirectionalDerivative",
            ):
                assert interface.get(flag) == "true", (tag, flag)
        assert ours.find("CoSimulation").get("canHandleVariableCommunicationStepSize") == "true"
        assert ours.get("numberOfEventIndicators") == str(len(EVENT_INDICATORS))


def test_model_structure(native):
    """Derivatives in state order, every output and derivative an initial unknown, and the declared
    dependencies (states and inputs) of nhfmu.fmu.native.builder.dependencies."""
    root = _root(native)
    names = [sv.get("name") for sv in root.find("ModelVariables").findall("ScalarVariable")]
    structure = root.find("ModelStructure")
    declared = {}
    for group in ("Outputs", "Derivatives"):
        for u in structure.find(group):
            declared[names[int(u.get("index")) - 1]] = [
                names[int(i) - 1] for i in u.get("dependencies").split()
            ]
    assert [n for n in declared if n.startswith("der(")] == [f"der({s})" for s in state_names(2)]
    assert declared == dependencies(2)
    initial = [names[int(u.get("index")) - 1] for u in structure.find("InitialUnknowns")]
    outputs = [v.name for v in native_variables(2) if v.causality == "output"]
    assert initial == outputs + [f"der({s})" for s in state_names(2)]
    files = [f.get("name") for f in root.find("CoSimulation").find("SourceFiles")]
    assert files == [f.get("name") for f in root.find("ModelExchange").find("SourceFiles")]
    with zipfile.ZipFile(native) as z:
        shipped = {n[len("sources/") :] for n in z.namelist() if n.startswith("sources/")}
    assert set(files) == {n for n in shipped if n.endswith(".c")}


# --- accuracy against the pythonfmu FMU -----------------------------------------------------------
STATE_OUTPUTS = ("theta[1]", "theta[2]", "X", "omega[1]", "omega[2]")
CODES = {"skate": 1, "violin": 2, "dead": 1, "spring": 2}


def _upward_crossings(t, x):
    """The times x crosses 0 upward, linearly interpolated between the samples."""
    k = np.flatnonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))
    return t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])


@pytest.mark.parametrize("constraint", [1, 2])
def test_co_simulation_agrees_with_the_reference_integration(native, constraint):
    """The headline case to 100 s at communication steps 0.001, 0.01 and 0.1 s against the
    reference integration at the FMU's rtol and atol (``nhfmu.physics.dynamics.integrate``: the
    readable equations through scipy's DOP853; p and E_kin from ``Column.observe``). Their
    roundings differ, so their step sequences part and each is only within its global error of the
    solution: theta, X, omega, p and the energies agree at every communication point to
    ``tolerances.implementations``, whose phase part grows with the periods of the limit cycle
    run; the cycle's period, which does not drift, agrees after 100 s to the bound of one
    period."""
    rtol = START["rtol"].default
    params = default_parameters(2, constraint=["skate", "violin"][constraint - 1])
    column = Column(params)
    for dt in (0.001, 0.01, 0.1):
        fmu = fmpy.simulate_fmu(
            str(native),
            stop_time=100.0,
            output_interval=dt,
            step_size=dt,
            start_values={"constraint": constraint},
        )
        t = fmu["time"]
        assert t[-1] == pytest.approx(100.0)
        ref = integrate(params, 100.0, rtol=rtol, atol=ATOL_RATIO * rtol, t_eval=t)
        N = params.N
        reference = {
            **{f"theta[{i + 1}]": ref.theta[:, i] for i in range(N)},
            **{f"omega[{i + 1}]": ref.omega[:, i] for i in range(N)},
            "X": ref.X,
            "E_diss": ref.E_diss,
        }
        periods = [
            np.diff(_upward_crossings(t, r["omega[1]"]))[-10:].mean() for r in (fmu, reference)
        ]
        every = slice(None)
        for name in STATE_OUTPUTS + ("E_diss", "p", "E_kin"):
            if name not in reference:  # from the state, on a 0.01 s grid (at most)
                every = slice(None, None, max(1, round(0.01 / dt)))
                reference[name] = np.array([column.observe(y)[name] for y in ref.y[every]])
            bound = tolerances.implementations(
                max(1.0, np.abs(reference[name]).max()), rtol, t[every], periods[1]
            )
            assert np.all(np.abs(fmu[name][every] - reference[name]) <= bound), name
        # the crossings' linear interpolation errs alike in both runs (the same samples' times)
        assert abs(periods[0] - periods[1]) <= tolerances.implementations(periods[1], rtol)
        assert abs(fmu["theta[1]"][-1]) > 0.1  # on the limit cycle, not at rest


@pytest.mark.parametrize("constraint", [1, 2])
def test_model_exchange_through_cvode_agrees(native, fmu_reference_stepper, constraint):
    """Model Exchange through fmpy's CVode at rtol 1e-12 against the pythonfmu FMU stepping the
    reference (``nhfmu.physics`` through scipy) with rtol 1e-12: theta(100 s) and the other states
    to 1e-7."""
    me = fmpy.simulate_fmu(
        str(native),
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=1e-12,
        stop_time=100.0,
        output_interval=0.1,
        start_values={"constraint": constraint},
    )
    cs = fmpy.simulate_fmu(
        str(fmu_reference_stepper),
        stop_time=100.0,
        output_interval=0.1,
        start_values={"constraint": constraint, "rtol": 1e-12},
    )
    for name in STATE_OUTPUTS:
        assert abs(me[name][-1] - cs[name][-1]) < 1e-7, name
    assert np.abs(me["theta[1]"] - cs["theta[1]"]).max() < 1e-7
    assert np.all(me["constraint_residual"] < 1e-12)


def _start_values(params, **extra):
    flat = params.flat()
    flat.pop("N")
    values = {k: CODES.get(v, v) if isinstance(v, str) else v for k, v in flat.items()}
    return dict(values, **extra)


@pytest.mark.parametrize("constraint", ["skate", "violin"])
@pytest.mark.parametrize("loading", ["dead", "spring"])
def test_three_random_bars(native_fmus, fmu_column_n3, constraint, loading):
    """N = 3, non-uniform random bars, beta0 = 0.2, every damping, a block mass, constant inputs:
    co-simulation against the pythonfmu FMU, Model Exchange (CVode) against it at rtol 1e-12, and
    the energy ledger E_kin + E_pot + E_diss - W_in, constant to 1e-8 of the energies."""
    params = random_case(3, constraint, loading, 0.2, [3, len(constraint), len(loading)]).replace(
        {"F": 5.0, "Delta": 0.05}
    )
    start = _start_values(params, **{"torque[1]": 0.3, "F_in": -0.5, "omega_start[2]": 0.2})
    names = ("theta[1]", "theta[2]", "theta[3]", "X", "omega[1]", "omega[3]")
    cs = [
        fmpy.simulate_fmu(str(fmu), stop_time=100.0, output_interval=0.01, start_values=start)
        for fmu in (native_fmus[3], fmu_column_n3)
    ]
    # the same C (native, and the pythonfmu FMU's compiled core) built twice: as two
    # implementations whose roundings may differ (another compiler's inlining or contraction)
    t = cs[1]["time"]
    cycle = tolerances.period(t, cs[1]["theta[1]"])
    for name in names:
        scale = max(1.0, np.abs(cs[1][name]).max())
        bound = tolerances.implementations(scale, START["rtol"].default, t[-1], cycle)
        assert abs(cs[0][name][-1] - cs[1][name][-1]) <= bound, name
    assert np.abs(cs[0]["theta[1]"]).max() > 1e-2 and cs[0]["W_in"][-1] != 0.0
    tight = dict(start, rtol=1e-12)
    reference = fmpy.simulate_fmu(
        str(fmu_column_n3), stop_time=100.0, output_interval=0.1, start_values=tight
    )
    me = fmpy.simulate_fmu(
        str(native_fmus[3]),
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=1e-12,
        stop_time=100.0,
        output_interval=0.1,
        start_values=start,
    )
    for name in names + ("E_diss", "W_in"):
        assert abs(me[name][-1] - reference[name][-1]) < 1e-7, name
    for run in (
        fmpy.simulate_fmu(
            str(native_fmus[3]), stop_time=100.0, output_interval=0.01, start_values=tight
        ),
        me,
    ):
        ledger = run["E_kin"] + run["E_pot"] + run["E_diss"] - run["W_in"]
        scale = max(np.abs(run[k]).max() for k in ("E_kin", "E_pot", "E_diss", "W_in"))
        assert np.abs(ledger - ledger[0]).max() < 1e-8 * scale


# --- directional derivatives through the FMU ------------------------------------------------------
def _jacobian(inst, unknowns, knowns):
    """d unknowns / d knowns from fmi2GetDirectionalDerivative, one seeded known at a time."""
    rows = [inst.vr[u] for u in unknowns]
    return np.array(
        [inst.fmu.getDirectionalDerivative(rows, [inst.vr[k]], [1.0]) for k in knowns]
    ).T


EQUILIBRIUM_CASES = {
    "headline": default_parameters(2),
    "violin-misaligned-spring": default_parameters(
        2, constraint="violin", loading="spring", beta0=0.1, Delta=0.5, ce=0.3, ctL=0.2, crL=0.1
    ),
}


@BY_BOTH_COMPILERS
@pytest.mark.parametrize("case", EQUILIBRIUM_CASES)
@pytest.mark.parametrize("interface", ["ModelExchange", "CoSimulation"])
def test_directional_derivatives_equal_the_linearization(native, case, interface):
    """At the equilibrium the exact Jacobian of the state derivatives and outputs is the linearized
    state space of nhfmu.linear.statespace (A, B, C, D; states theta, omega and, where X is not
    cyclic, X) to 1e-8."""
    params = EQUILIBRIUM_CASES[case]
    lin = linearization(params)
    q0 = lin.equilibrium.q
    start = _start_values(
        params,
        X_start=float(q0[2]),
        **{
            "theta_start[1]": float(q0[0]),
            "theta_start[2]": float(q0[1]),
            "omega_start[1]": 0.0,
            "omega_start[2]": 0.0,
        },
    )
    integers = {k: start.pop(k) for k in ("constraint", "loading")}
    inst = Instance(native, interface=interface).initialize(start=start, integers=integers)
    derivatives = [f"der({s})" for s in lin.states]
    blocks = {
        "A": _jacobian(inst, derivatives, lin.states),
        "B": _jacobian(inst, derivatives, lin.inputs),
        "C": _jacobian(inst, lin.outputs, lin.states),
        "D": _jacobian(inst, lin.outputs, lin.inputs),
    }
    inst.close()
    assert lin.keep_X == (case != "headline")
    for name, got in blocks.items():
        expected = getattr(lin, name)
        assert np.abs(got - expected).max() < 1e-8 * max(1.0, np.abs(expected).max()), name
    A = blocks["A"]
    assert (
        np.abs(A[-2:, :2]).max() > 1.0 and np.abs(blocks["D"][-1]).max() > 0.1
    )  # stiffness, p's feedthrough
    if lin.keep_X:  # the spring and (L - X) sin beta0 couple X into the accelerations
        assert np.abs(A[-2:, 2]).max() > 1.0


def _me_instance(native, params, z, u, name="me"):
    start = _start_values(
        params,
        X_start=float(z[2]),
        **{
            "theta_start[1]": float(z[0]),
            "theta_start[2]": float(z[1]),
            "omega_start[1]": float(z[3]),
            "omega_start[2]": float(z[4]),
            "F_in": float(u[0]),
            "torque[1]": float(u[1]),
            "torque[2]": float(u[2]),
        },
    )
    integers = {k: start.pop(k) for k in ("constraint", "loading")}
    return Instance(native, name, interface="ModelExchange").initialize(
        start=start, integers=integers
    )


def test_declared_dependencies_are_the_jacobian_pattern(native):
    """Over every constraint, loading and beta0 at random states with inputs, the nonzero entries of
    the Jacobian (directional derivatives) are declared dependencies, and together they are all of
    them: the declared dependencies are exact as a pattern over the parameter space (the residual
    |a . qdot| is declared on the states it is computed from)."""
    declared = dependencies(2)
    integers = {v.name for v in stability_variables() if v.type != "Real"}  # flags
    unknowns = [u for u in declared if u not in integers]
    knowns = state_names(2) + ["F_in", "torque[1]", "torque[2]"]
    seen = {u: set() for u in unknowns}
    rng = np.random.default_rng(5)
    for constraint in ("skate", "violin"):
        for loading in ("dead", "spring"):
            for beta0 in (0.0, 0.3):
                params = random_case(2, constraint, loading, beta0, [2, beta0 > 0])
                inst = _me_instance(native, params, rng.normal(size=5) * 0.5, rng.normal(size=3))
                J = _jacobian(inst, unknowns, knowns)
                inst.close()
                for i, u in enumerate(unknowns):
                    seen[u] |= {k for j, k in enumerate(knowns) if J[i, j] != 0.0}
    for u in unknowns:
        assert seen[u] <= set(declared[u]), u
        if (
            u != "constraint_residual"
        ):  # rounding noise of a . qdot, identically 0: its derivative is 0
            assert seen[u] == set(declared[u]), u


@BY_BOTH_COMPILERS
def test_directional_derivatives_match_differences_of_the_fmu(native):
    """Each column of the FMU's Jacobian against central differences of fmi2GetDerivatives and
    getReal (through fmi2SetContinuousStates and the inputs): the value references map to the right
    states, derivatives, outputs and inputs."""
    params = random_case(2, "violin", "spring", 0.3, [11])
    z0, u0 = np.array([0.3, -0.2, 0.1, 0.4, -0.6, 0.0, 0.0]), np.array([0.5, -0.3, 0.2])
    inst = _me_instance(native, params, z0, u0)
    stability = {v.name for v in stability_variables()}
    outputs = [
        v.name for v in fmu_variables(2) if v.causality == "output" and v.name not in stability
    ]
    derivatives = [f"der({s})" for s in state_names(2)]
    inputs = ["F_in", "torque[1]", "torque[2]"]
    J = _jacobian(inst, derivatives + outputs, state_names(2) + inputs)

    def values(z, u):
        inst.fmu.setContinuousStates((ctypes.c_double * 7)(*z), 7)
        inst.set(**dict(zip(inputs, u, strict=True)))
        dx = (ctypes.c_double * 7)()
        inst.fmu.getDerivatives(dx, 7)
        return np.concatenate([list(dx), inst.get(*outputs)])

    h = 1e-6
    for j in range(10):
        e = np.zeros(10)
        e[j] = h
        column = (values(z0 + e[:7], u0 + e[7:]) - values(z0 - e[:7], u0 - e[7:])) / (2 * h)
        assert np.abs(J[:, j] - column).max() < 1e-6 * max(1.0, np.abs(column).max()), j
    inst.close()


# --- FMU states, reset, instances -----------------------------------------------------------------
NAMES = ("theta[1]", "theta[2]", "omega[1]", "X", "p", "E_diss")


@BY_BOTH_COMPILERS
def test_get_set_and_serialized_state_continue_bit_identically(native):
    inst = Instance(native).initialize()
    inst.step(0.01, 300)
    state = inst.fmu.getFMUstate()
    t_saved = inst.time
    inst.set(
        F=80.0, **{"torque[1]": 0.1}
    )  # pending and input changes after the save are undone by it
    first = inst.step(0.013, 200, record=NAMES)  # a variable communication step
    inst.fmu.setFMUstate(state)
    inst.time = t_saved
    inst.set(F=80.0, **{"torque[1]": 0.1})
    assert inst.step(0.013, 200, record=NAMES) == first
    blob = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    other = Instance(native, "other", unzip=inst.unzip).initialize(start={"rtol": 1e-10})
    other.step(0.01, 5)
    restored = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUstate(restored)  # the state carries its tolerances and parameters
    other.time = t_saved
    other.set(F=80.0, **{"torque[1]": 0.1})
    assert other.step(0.013, 200, record=NAMES) == first
    assert other.get("F") == [80.0]
    other.fmu.freeFMUstate(restored)
    with pytest.raises(FMICallException, match="status 3"):  # not a state of this FMU
        other.fmu.deSerializeFMUstate(bytes(len(blob)))
    assert "not a serialized state of this FMU" in other.text()
    inst.close()
    other.close()


@BY_BOTH_COMPILERS
def test_model_exchange_state_round_trip(native):
    inst = Instance(native, interface="ModelExchange").initialize(start={"omega_start[1]": 0.2})
    x = (ctypes.c_double * 7)(0.1, -0.2, 0.05, 0.3, 0.1, 1.0, 2.0)
    inst.fmu.setTime(1.5)
    inst.fmu.setContinuousStates(x, 7)
    state = inst.fmu.getFMUstate()
    before = inst.get("p", "E_kin", "der(omega[1])")
    inst.fmu.setContinuousStates((ctypes.c_double * 7)(*([0.0] * 7)), 7)
    assert inst.get("p", "E_kin", "der(omega[1])") != before
    inst.fmu.setFMUstate(state)
    assert inst.get("p", "E_kin", "der(omega[1])") == before
    got = (ctypes.c_double * 7)()
    inst.fmu.getContinuousStates(got, 7)
    assert list(got) == list(x)
    inst.fmu.freeFMUstate(state)
    inst.close()


def test_reset_returns_to_the_start_values(native):
    inst = Instance(native).initialize(start={"omega_start[1]": 0.03})
    start = inst.get("omega[1]", "theta[1]", "E_kin")
    inst.step(0.05, 40)
    assert inst.get("omega[1]")[0] != start[0]
    inst.fmu.reset()
    inst.initialize()
    assert inst.get("omega[1]")[0] == 0.01  # the default again
    inst.fmu.reset()
    inst.initialize(start={"omega_start[1]": 0.03})
    assert inst.get("omega[1]", "theta[1]", "E_kin") == start
    inst.close()


@BY_BOTH_COMPILERS
def test_instances_are_independent(native):
    """Two co-simulation instances stepped alternately and a Model Exchange instance of the same
    binary in between: each ends where it ends alone."""
    a = Instance(native, "a").initialize()
    b = Instance(native, "b", unzip=a.unzip).initialize(start={"F": 60.0, "omega_start[1]": 0.02})
    m = Instance(native, "m", unzip=a.unzip, interface="ModelExchange").initialize(
        start={"F": 10.0}
    )
    dx = (ctypes.c_double * 7)()
    for _ in range(300):
        a.step(0.01)
        b.step(0.02)
        m.fmu.getDerivatives(dx, 7)
    ra, rb = a.get("theta[1]", "X"), b.get("theta[1]", "X")
    solo = Instance(native, "solo", unzip=a.unzip).initialize()
    solo.step(0.01, 300)
    assert solo.get("theta[1]", "X") == ra and ra != rb
    for inst in (a, b, m, solo):
        inst.close()


# --- behaviour side by side with the pythonfmu FMU ------------------------------------------------
def _side_by_side(native, python_fmu, scenario):
    """(statuses, problem messages) of a scenario in each FMU"""
    results = []
    for fmu in (native, python_fmu):
        inst = Instance(fmu)
        scenario(inst)
        results.append((inst.statuses, inst.problems(), inst))
    return results


def _bad_values(inst):
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    for name, value in [
        ("m[1]", -1.0),
        ("k[2]", 0.0),
        ("beta0", 2.0),
        ("l[1]", math.nan),
        ("ci", -0.5),
        ("rtol", 0.0),
        ("rtol", 0.011),
        ("beta0", -math.pi / 2),
        ("F", math.inf),
        ("d[1]", -1e-300),
        ("K", -1e16),
        ("MX", -123456.789),
        ("theta_start[1]", math.inf),
        ("F_in", math.nan),
        ("torque[2]", -math.inf),
        ("theta[1]", 1.0),
    ]:
        inst.call("setReal", [inst.vr[name]], [value])
    for name, value in [("constraint", 3), ("loading", 0), ("N", 3)]:
        inst.call("setInteger", [inst.vr[name]], [value])
    inst.call("exitInitializationMode")
    inst.call("setReal", [inst.vr["m[1]"]], [2.0])  # fixed after initialization
    inst.call("setReal", [inst.vr["ce"]], [-1.0])  # tunable, but invalid
    inst.call("doStep", 0.0, -0.01)
    inst.call("doStep", 0.5, 0.01)
    inst.call("doStep", 0.0, 0.01)


def _refused_initialization(start):
    def scenario(inst):
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        for name, value in start.items():
            inst.call(
                "setReal" if isinstance(value, float) else "setInteger", [inst.vr[name]], [value]
            )
        inst.call("getReal", [inst.vr["theta[1]"], inst.vr["p"]])
        inst.call("exitInitializationMode")
        inst.call("doStep", 0.0, 0.01)
        inst.call("doStep", 0.0, 0.01)

    return scenario


def _mid_run(inst):
    inst.initialize(integers={"loading": 2})
    inst.step(0.01, 10)
    inst.call("setReal", [inst.vr["K"]], [0.0])  # valid alone, not with spring loading
    inst.call("doStep", inst.time, 0.01)
    inst.call("setReal", [inst.vr["K"]], [1e300])
    inst.call("doStep", inst.time, 0.01)
    inst.call("doStep", inst.time, 0.01)


SCENARIOS = {
    "bad values": _bad_values,
    "d > l": _refused_initialization({"d[1]": 0.6}),
    "K = 0 with spring": _refused_initialization({"loading": 2, "K": 0.0}),
    "no inertia": _refused_initialization({"m[1]": 0.0, "m[2]": 0.0, "ML": 0.0, "IrL": 0.0}),
    "skate across the guide": _refused_initialization({"theta_start[2]": math.pi / 2}),
    "overflowing start": _refused_initialization({"omega_start[1]": 1e300}),
    "failing step": _mid_run,
}


@BY_BOTH_COMPILERS
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_bad_input_is_refused_as_the_pythonfmu_fmu_refuses_it(native, fmu_path, scenario):
    """The same statuses (fmi2Error for an invalid value, a fixed parameter after initialization,
    an inconsistent set at initialization; fmi2Discard for a refused or failing step, then
    fmi2Error) and the very same messages, naming the variable, its value as Python prints it, and
    its range."""
    (ours, our_text, mine), (theirs, their_text, reference) = _side_by_side(
        native, fmu_path, SCENARIOS[scenario]
    )
    assert ours == theirs
    assert our_text == their_text
    assert any(status >= 3 for status in ours) and all(
        status <= 3 for status in ours
    )  # never fmi2Fatal
    joined = "\n".join(m for _, m in our_text)
    if scenario == "bad values":
        for words in (
            "parameter m[1] = -1.0 is invalid: allowed a finite number >= 0",
            "parameter beta0 = -1.5707963267948966 is invalid",
            "parameter K = -1e+16 is invalid",
            "parameter MX = -123456.789 is invalid",
            "input F_in = nan refused",
            "parameter constraint = 3 is invalid: allowed one of 'skate' (= 1), 'violin' (= 2)",
            "parameter m[1] is fixed",
            "communication step size -0.01",
            "differs from the FMU's time",
        ):
            assert words in joined
        assert mine.get("m[1]", "ce") == [0.5, 0.0]  # the refused values did not stick
    if scenario == "failing step":
        assert (
            "previous values stay in effect: "
            "parameter K = 0.0 is invalid: allowed K > 0 for spring loading" in joined
        )
        assert "do_step failed (fmi2Discard, terminated)" in joined and mine.fmu.getBooleanStatus(3)
        assert mine.fmu.getRealStatus(2) == pytest.approx(0.1)  # fmi2LastSuccessfulTime
        after = mine.get(*NAMES)
        assert all(math.isfinite(v) for v in after)
    for inst in (mine, reference):
        inst.close()


@BY_BOTH_COMPILERS
def test_failing_step_stops_fmpy_with_finite_results(native):
    """F = 1e300 overflows the state: fmi2Discard, the FMU reports terminated, fmpy stops there and
    every output it recorded is finite; the state stays at the last communication point. From the
    start, whether the integrator's first step size comes out tiny (then the step discards) or
    underflows to 0 (then initialization is refused, fmi2Error with the reason) is decided in the
    last bits of products near the overflow: C contracted into FMAs (aarch64's compilers by
    default, CI's second pass) takes the second way; either is a clear refusal."""
    assert_huge_load_from_the_start_is_refused(native, "initialization refused: initial step size")
    inst = Instance(native).initialize()
    inst.step(0.01, 10)
    before = inst.get(*NAMES)
    inst.set(F=1e300)
    inst.call("doStep", inst.time, 0.01)
    after = inst.get(*NAMES)
    assert inst.statuses == [2] and all(math.isfinite(v) for v in after)
    assert [after[i] for i in (0, 1, 2, 3, 5)] == [
        before[i] for i in (0, 1, 2, 3, 5)
    ]  # the state stays
    inst.close()


# (start values, values set after initialization, communication step from t = 0)
RUNAWAY = {
    "F_in = 1e30": ({}, {"F_in": 1e30}, 0.01),
    "torque[1] = 1e20": ({}, {"torque[1]": 1e20}, 0.01),
    "ci = 1e12": ({}, {"ci": 1e12}, 0.01),
    **{
        f"{name} = 1e30": ({name: 1e30}, {}, 0.01)
        for name in ("k[1]", "ce", "ctL", "crL", "F", "theta_start[1]", "omega_start[1]")
    },
    "doStep(0, 1e6)": ({}, {}, 1e6),
    "doStep(0, 1e308)": ({}, {}, 1e308),
}


#: the cases the reference stepper runs too: those its step floor ends at once, and of those that
#: take MAX_STEPS steps one (each takes the reference 30 to 45 s of CPU: 1.5 to 2.2 ms a step)
REFERENCE_RUNAWAY = [
    case for case in RUNAWAY if case not in ("torque[1] = 1e20", "k[1] = 1e30", "doStep(0, 1e6)")
]
#: CPU seconds a runaway step may take: the C's MAX_STEPS steps take ~0.03 s; the reference's
#: MAX_STEPS steps at 5 ms each (its Python right-hand side, a few attempts per step)
RUNAWAY_CPU = {"native": 4.0, "compiled core": 4.0, "reference stepper": MAX_STEPS * 5e-3}


@pytest.mark.parametrize(
    "case, stepping",
    [(case, stepping) for stepping in ("native", "compiled core") for case in RUNAWAY]
    + [(case, "reference stepper") for case in REFERENCE_RUNAWAY],
    ids=lambda value: value,
)
def test_runaway_step_from_zero_is_discarded_within_seconds(
    native, fmu_path, fmu_reference_stepper, case, stepping
):
    """A huge but valid input or parameter, or a huge step, from t = 0: fmi2Discard with a message
    (the step size floor is 10 ulp of max(|t|, |t_end|), not of t alone, which is 5e-323 at t = 0;
    and at most MAX_STEPS integrator steps per communication step) within seconds (the reference:
    within a minute or two), where the integrator ran for ever before."""
    fmu = {"native": native, "compiled core": fmu_path, "reference stepper": fmu_reference_stepper}
    start, after, h = RUNAWAY[case]
    inst = Instance(fmu[stepping])
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    for name, value in start.items():
        inst.call("setReal", [inst.vr[name]], [value])
    inst.call("exitInitializationMode")
    for name, value in after.items():
        inst.call("setReal", [inst.vr[name]], [value])
    began = time.process_time()  # CPU time: a bound that a loaded machine does not move
    inst.call("doStep", 0.0, h)
    took = time.process_time() - began
    refused = [m for s, m in inst.problems() if s >= 2]
    assert inst.statuses[-1] >= 2 and refused, inst.statuses  # Discard (or an earlier refusal)
    # not a speed test: bounded at all (the integrator ran for ever before), MAX_STEPS steps
    assert took < RUNAWAY_CPU[stepping]
    if inst.statuses == [0] * (len(inst.statuses) - 1) + [2]:
        assert any(
            "underflow" in m or f"more than {MAX_STEPS} integrator steps" in m for m in refused
        ), refused
    inst.close()


@BY_BOTH_COMPILERS
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_times_are_refused_and_the_instance_goes_on(native, bad):
    """fmi2DoStep(currentCommunicationPoint), fmi2SetupExperiment(startTime, a defined stopTime)
    and fmi2SetTime refuse a time that is not a finite number with fmi2Error and a message, and
    the instance goes on (a NaN point used to terminate it: "cannot go back in time from 0.5 to
    nan"; the others were accepted)."""
    text = repr(bad)
    inst = Instance(native).initialize()
    inst.step(0.5)
    inst.call("doStep", bad, 0.01)
    assert inst.statuses == [3]
    assert inst.problems()[-1] == (
        3,
        f"fmi2DoStep: currentCommunicationPoint = {text} is invalid: allowed a finite number",
    )
    assert not inst.fmu.getBooleanStatus(3)  # fmi2Terminated
    assert inst.fmu.getRealStatus(2) == 0.5  # fmi2LastSuccessfulTime
    inst.step(0.01)  # goes on from 0.5
    assert inst.fmu.getRealStatus(2) == 0.51
    inst.close()
    for kind, arguments, argument in (
        ("CoSimulation", (None, bad, None), "startTime"),
        ("ModelExchange", (None, 0.0, bad), "stopTime"),
    ):
        inst = Instance(native, interface=kind)
        inst.call("setupExperiment", *arguments)
        assert inst.statuses == [3]
        assert inst.problems()[-1][1] == (
            f"fmi2SetupExperiment: {argument} = {text} is invalid: allowed a finite number"
        )
        inst.initialize()  # the instance is still to be set up
        if kind == "ModelExchange":
            inst.call("setTime", bad)
            inst.call("setTime", 0.25)
            assert inst.statuses == [3, 3, 0]
            assert inst.problems()[-1][1] == (
                f"fmi2SetTime: time = {text} is invalid: allowed a finite number"
            )
        inst.close()


@BY_BOTH_COMPILERS
def test_a_foreign_state_pointer_is_refused_reading_its_first_bytes_only(native):
    """fmi2SetFMUstate and the other state functions check the block's magic word before reading
    anything else: a foreign block at the end of readable memory (a guard page after it) is refused
    with fmi2Error, where the old check read the whole ~17 kB header from it (and crashed here)."""
    import mmap

    page = mmap.PAGESIZE
    memory = mmap.mmap(-1, 2 * page)
    base = ctypes.addressof(ctypes.c_char.from_buffer(memory))
    libc = ctypes.CDLL(None)
    libc.mprotect.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    assert libc.mprotect(base + page, page, 0) == 0  # PROT_NONE
    foreign = base + page - 16  # 16 readable bytes: a plausible size field, then the guard page
    ctypes.c_size_t.from_address(foreign).value = 20000
    inst = Instance(native).initialize()
    inst.call("setFMUstate", ctypes.c_void_p(foreign))
    size = ctypes.c_size_t()
    inst.call("fmi2SerializedFMUstateSize", inst.fmu.component, foreign, ctypes.byref(size))
    inst.call("fmi2SetFMUstate", inst.fmu.component, None)
    assert inst.statuses == [3, 3, 3]
    assert [m for _, m in inst.problems()] == [
        "fmi2SetFMUstate: not an FMU state of this FMU (fmi2GetFMUstate makes them)",
        "fmi2SerializedFMUstateSize: not an FMU state of this FMU (fmi2GetFMUstate makes them)",
        "fmi2SetFMUstate: no state (NULL)",
    ]
    inst.step(0.01)  # the instance goes on; its own states still load
    state = inst.fmu.getFMUstate()
    inst.step(0.01)
    inst.fmu.setFMUstate(state)
    inst.fmu.freeFMUstate(state)
    inst.close()
    libc.mprotect(base + page, page, 3)
    memory.close()


@BY_BOTH_COMPILERS
def test_model_exchange_never_hands_out_stale_or_infinite_values(native):
    """A non-finite state is refused naming it (fmi2Error, the states unchanged); at a state the
    model cannot evaluate (the spring energy of theta[1] = 1e154 overflows) getReal is fmi2Discard
    (it was fmi2Warning with the previous point's values, then fmi2Error); a derivative that
    overflows is fmi2Discard and leaves the caller's array as it was (inf was written into it)."""
    inst = Instance(native, interface="ModelExchange").initialize()
    x = (ctypes.c_double * 7)(0.3, 0.0, 0.0, 0.01, 0.01, 0.0, 0.0)
    inst.fmu.setContinuousStates(x, 7)
    before = inst.get("theta[1]", "E_kin")
    x[0] = math.nan
    inst.call("setContinuousStates", x, 7)
    assert inst.statuses == [3] and inst.problems()[-1][1] == (
        "fmi2SetContinuousStates: state theta[1] = nan is invalid: allowed a finite number"
    )
    assert inst.get("theta[1]", "E_kin") == before  # the state did not change
    x[0] = 1e154
    inst.fmu.setContinuousStates(x, 7)
    inst.call("getReal", [inst.vr["theta[1]"], inst.vr["E_kin"]])
    assert inst.statuses == [3, 2]
    assert inst.problems()[-1][1].startswith(
        "outputs not available: non-finite values at the state"
    )
    dx = (ctypes.c_double * 7)()
    inst.fmu.getDerivatives(dx, 7)  # finite: theta enters the derivatives through sin, cos, k theta
    assert all(math.isfinite(v) for v in dx)
    inst.fmu.setContinuousStates((ctypes.c_double * 7)(0.0, 0.0, 0.0, 1e300, 0.01, 0.0, 0.0), 7)
    dx = (ctypes.c_double * 7)(*[7.0] * 7)
    inst.call("getDerivatives", dx, 7)
    assert inst.statuses == [3, 2, 2] and list(dx) == [7.0] * 7
    inst.close()


@BY_BOTH_COMPILERS
def test_an_unknown_fmu_type_and_a_nan_seed_are_refused_naming_them(native):
    """fmi2Instantiate with fmuType 7 returns NULL with a message (it made a Co-Simulation
    instance); a NaN seed of a directional derivative is refused naming the seed (the message
    blamed the state)."""
    inst = Instance(native, interface="ModelExchange")
    component = inst.fmu.fmi2Instantiate(
        b"seven", 7, inst.md.guid.encode(), b"", ctypes.byref(inst._cb), False, True
    )
    assert component is None
    assert inst.messages[-1][2] == (
        "fmi2Instantiate: fmuType = 7 is invalid: allowed fmi2ModelExchange (= 0) or "
        "fmi2CoSimulation (= 1)"
    )
    inst.initialize()
    inst.call(
        "getDirectionalDerivative", [inst.vr["der(omega[1])"]], [inst.vr["theta[1]"]], [math.nan]
    )
    assert inst.statuses == [3]
    assert inst.problems()[-1][1] == (
        "fmi2GetDirectionalDerivative: the seed dvKnown[0] = nan of theta[1] is invalid: "
        "allowed a finite number"
    )
    inst.close()


def test_model_exchange_refuses_what_it_cannot_evaluate(native):
    """No derivative where the skate stands across the guide, none for a state too large: both
    fmi2Discard (the values cannot be computed there; the solver may retry shorter), and getReal
    there too, never a NaN derivative or output."""
    inst = Instance(native, interface="ModelExchange").initialize()
    dx = (ctypes.c_double * 7)()
    inst.fmu.setContinuousStates(
        (ctypes.c_double * 7)(0.0, math.pi / 2, 0.0, 0.1, 0.1, 0.0, 0.0), 7
    )
    inst.call("getDerivatives", dx, 7)
    inst.fmu.setContinuousStates((ctypes.c_double * 7)(0.0, 0.0, 0.0, 1e300, 0.01, 0.0, 0.0), 7)
    inst.call("getDerivatives", dx, 7)
    assert inst.statuses == [2, 2]
    assert "cannot be solved for Xdot" in inst.text() and "non-finite" in inst.text()
    inst.call("getReal", [inst.vr["theta[1]"], inst.vr["p"]])  # never the last point's values
    assert inst.statuses == [2, 2, 2]
    inst.close()


@BY_BOTH_COMPILERS
def test_tunable_and_input_changes_as_in_the_pythonfmu_fmu(native, fmu_path):
    """Tunables wait for the next step, inputs act from it: the integrator restarts at the
    communication time with the same log line, and both FMUs end at the same state."""
    runs = []
    for fmu in (native, fmu_path):
        inst = Instance(fmu).initialize()
        inst.step(0.01, 1000)
        inst.set(F=70.0, ci=1.0, **{"torque[1]": 0.2, "F_in": 0.3})
        frozen = inst.get("p", "E_pot")  # no output moves before the step
        inst.step(0.01, 500)
        inst.set(**{"torque[1]": 0.0})
        inst.step(0.01, 500)
        restarts = [m for _, _, m in inst.messages if m.startswith("integrator restarted")]
        runs.append((inst.get(*NAMES, "W_in"), restarts, frozen))
        inst.close()
    (ours, our_restarts, our_frozen), (theirs, their_restarts, their_frozen) = runs
    assert np.abs(np.array(ours) - theirs).max() < 1e-9
    assert our_restarts == their_restarts and len(our_restarts) == 3
    assert (
        "restarted at t = 10 s (tunable parameters changed: ci = 1.5 -> 1, F = 83.9718 -> 70)"
        in our_restarts[0]
    )
    assert np.abs(np.array(our_frozen) - their_frozen).max() < 1e-12


def test_outputs_before_initialization(native, fmu_path):
    """In initialization mode the outputs follow the start values (as the pythonfmu FMU's
    provisional stepper gives them)."""
    values = []
    for fmu in (native, fmu_path):
        inst = Instance(fmu)
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.set(**{"omega_start[1]": 0.3, "theta_start[2]": 0.2, "F_in": 0.5})
        values.append(inst.get("theta[2]", "omega[1]", "Xdot", "p", "E_kin", "E_pot", "yL"))
        inst.close()
    assert values[0][:2] == [0.2, 0.3]
    assert np.abs(np.array(values[0]) - values[1]).max() < 1e-12 * np.abs(values[1]).max()


# --- portability ----------------------------------------------------------------------------------
def _unzip(fmu, folder):
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


def _exported(library):
    out = subprocess.run(
        ["nm", "-D", "--defined-only", str(library)], capture_output=True, text=True, check=True
    )
    return sorted(line.split()[-1] for line in out.stdout.splitlines() if line.strip())


def _fmi2_functions():
    """The names of the FMI 2.0 API (fmi2FunctionTypes.h's typedefs)."""
    import re

    text = (fmi_headers() / "fmi2FunctionTypes.h").read_text()
    return sorted(set(re.findall(r"typedef\s+[\w\s*]+?\b(fmi2\w+)TYPE\s*\(", text)))


@BY_BOTH_COMPILERS
@NOT_UNDER_SANITIZERS
@pytest.mark.skipif(shutil.which("ldd") is None or shutil.which("nm") is None, reason="no ldd / nm")
def test_binary_needs_only_libc_and_libm_and_exports_only_fmi2(native, tmp_path):
    library = _unzip(native, tmp_path) / "binaries" / "linux64" / "NonholonomicColumnNative_N2.so"
    ldd = subprocess.run(["ldd", str(library)], capture_output=True, text=True, check=True).stdout
    needed = {line.split()[0] for line in ldd.splitlines() if line.strip()}
    assert needed - {"linux-vdso.so.1"} <= {"libm.so.6", "libc.so.6", "/lib64/ld-linux-x86-64.so.2"}
    assert {"libm.so.6", "libc.so.6"} <= needed
    assert _exported(library) == _fmi2_functions() and len(_fmi2_functions()) == 44


@BY_BOTH_COMPILERS
@pytest.mark.skipif(shutil.which("readelf") is None, reason="no readelf")
def test_the_binary_is_the_named_compilers(native, request, tmp_path):
    """The binary the parametrized tests run comes from the compiler they name: the system's GCC,
    or zig's clang and LLD (its .comment section says so)."""
    library = _unzip(native, tmp_path) / "binaries" / "linux64" / "NonholonomicColumnNative_N2.so"
    comment = subprocess.run(
        ["readelf", "-p", ".comment", str(library)], capture_output=True, text=True, check=True
    ).stdout
    if request.node.callspec.params["native"] == "system":
        assert "GCC:" in comment and "LLD" not in comment
    else:
        assert "clang" in comment and "LLD" in comment and "GCC:" not in comment


def _compile_host(source, target):
    return compile_c_host(source, target, "-O1")


@BY_BOTH_COMPILERS
@pytest.mark.skipif(
    shutil.which("gcc") is None and shutil.which("cc") is None, reason="no C compiler"
)
def test_runs_from_any_folder_with_an_empty_environment(native, tmp_path):
    """The C host of the suite loads the unzipped FMU from another folder with `env -i`: no
    Python, no variables; it prints what fmpy gets."""
    host = _compile_host(HERE / "c_host" / "fmu_host.c", tmp_path / "fmu_host")
    unzip = _unzip(native, tmp_path / "somewhere" / "fmu")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    md = read_model_description(str(native))
    names = ["theta[1]", "theta[2]", "omega[1]", "X", "p", "E_kin", "E_diss"]
    vr = {v.name: v.valueReference for v in md.modelVariables}
    settings = {"omega_start[1]": 0.02, "F": 80.0}
    run = subprocess.run(
        [
            "env",
            "-i",
            str(host),
            str(unzip),
            md.coSimulation.modelIdentifier,
            md.guid,
            "20",
            "0.01",
            ",".join(str(vr[n]) for n in names),
        ]
        + [f"{vr[k]}={v!r}" for k, v in settings.items()],
        capture_output=True,
        text=True,
        cwd=elsewhere,
        timeout=60,
        check=False,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    rows = np.array([[float(x) for x in line.split(",")] for line in run.stdout.split()])
    res = fmpy.simulate_fmu(
        str(native), stop_time=20.0, output_interval=0.01, start_values=settings, output=names
    )
    assert rows.shape == (len(res), len(names) + 1)
    for j, name in enumerate(names, start=1):
        assert np.abs(rows[:, j] - res[name]).max() < 1e-12 * max(1.0, np.abs(res[name]).max()), (
            name
        )


@pytest.mark.skipif(shutil.which("cmake") is None, reason="no cmake for fmpy's source build")
def test_builds_from_its_sources_through_fmpy(native, tmp_path):
    """Delete binaries/, compile sources/ with fmpy (its CMake project reads the modelDescription's
    SourceFiles), simulate: the same results, and the rebuilt binary exports the fmi2 API only."""
    from fmpy.build import build_platform_binary

    unzip = _unzip(native, tmp_path / "fmu")
    shutil.rmtree(unzip / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(unzip, build_dir=tmp_path / "build")
    library = unzip / "binaries" / "linux64" / "NonholonomicColumnNative_N2.so"
    assert library.exists() and _exported(library) == _fmi2_functions()
    rebuilt = fmpy.simulate_fmu(str(unzip), stop_time=20.0, output_interval=0.01)
    shipped = fmpy.simulate_fmu(str(native), stop_time=20.0, output_interval=0.01)
    # fmpy's build takes its own flags (NHFMU_EXTRA_CFLAGS not among them): the same C compiled
    # otherwise, two implementations of one integrator at the default rtol
    t = shipped["time"]
    cycle = tolerances.period(t, shipped["theta[1]"])
    for name in STATE_OUTPUTS + ("p",):
        scale = max(1.0, np.abs(shipped[name]).max())
        bound = tolerances.implementations(scale, START["rtol"].default, t, cycle)
        assert np.all(np.abs(rebuilt[name] - shipped[name]) <= bound), name
    me = fmpy.simulate_fmu(str(unzip), fmi_type="ModelExchange", stop_time=5.0, output_interval=0.1)
    assert np.all(np.isfinite(me["theta[1]"]))


#: the C programs that take every path of an FMU (tests/fmu/c_host/): the FMU they exercise
EXERCISES = {
    "native_exercise": "FMI 2.0 column",
    "fmi3_exercise": "FMI 3.0 column",
    "controller_exercise": "FMI 2.0 controller",
}


def test_the_exercisers_share_one_loader():
    """EXPECT, LOAD and the loading of the binary live in tests/fmu/c_host/exercise.h, once."""
    for exercise in EXERCISES:
        text = (HERE / "c_host" / f"{exercise}.c").read_text()
        assert '#include "exercise.h"' in text and "open_binary(argc, argv" in text, exercise
        assert not re.search(r"dlopen\(|#define (LOAD|EXPECT)|static int failures", text), exercise


@pytest.fixture(scope="module")
def exercised(native, native_builds, tmp_path_factory):
    """{exercise: (unzipped FMU, modelIdentifier, GUID or instantiation token)}."""
    folder = tmp_path_factory.mktemp("exercised")
    fmus = {
        "native_exercise": native,
        "fmi3_exercise": native_builds[3],
        "controller_exercise": native_builds["controller"],
    }
    runs = {}
    for exercise, fmu in fmus.items():
        md = read_model_description(str(fmu))
        runs[exercise] = (
            _unzip(fmu, folder / exercise),
            md.coSimulation.modelIdentifier,
            md.guid or md.instantiationToken,
        )
    return runs


@pytest.mark.parametrize("exercise", list(EXERCISES))
@pytest.mark.skipif(
    not sanitizing() and shutil.which("valgrind") is None, reason="no valgrind (nor NHFMU_SANITIZE)"
)
def test_memory_checkers_find_no_error_and_no_leak(exercised, exercise, tmp_path):
    """tests/fmu/c_host/<exercise>.c takes every path of an FMU (Co-Simulation and Model Exchange,
    1000 steps each, refusals, FMU states and corrupted copies, directional derivatives, a failing
    step, reset, free) under valgrind's memcheck; under NHFMU_SANITIZE, compiled with the
    sanitizers as the FMU is, with ASan's leak check."""
    program = _compile_host(HERE / "c_host" / f"{exercise}.c", tmp_path / exercise)
    unzip, model_identifier, token = exercised[exercise]
    arguments = [str(program), str(unzip), model_identifier, token]
    if sanitizing():  # ASan's own report; halt at the first error, leaks checked at the exit
        env = {"ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1", "UBSAN_OPTIONS": "halt_on_error=1"}
        run = subprocess.run(arguments, capture_output=True, text=True, env=env, timeout=120)
        assert run.returncode == 0 and "ERROR: " not in run.stderr, run.stderr[-3000:]
        return
    memcheck = [
        "valgrind",
        "--error-exitcode=9",
        "--leak-check=full",
        "--errors-for-leak-kinds=all",
    ]
    run = subprocess.run(memcheck + arguments, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in run.stderr and "All heap blocks were freed" in run.stderr


def test_command_line_builds_the_native_fmu(tmp_path, capsys):
    from nhfmu.cli import main

    assert main(["build", "--native", "--bars", "1", "--out", str(tmp_path)]) == 0
    path = Path(capsys.readouterr().out.strip())
    assert path == tmp_path / "NonholonomicColumnNative_N1.fmu" and path.exists()
    res = fmpy.simulate_fmu(str(path), stop_time=1.0)
    assert np.all(np.isfinite(res["theta[1]"]))
