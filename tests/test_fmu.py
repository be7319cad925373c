"""The NonholonomicColumn FMU (issue 3): build, validation, accuracy, state, hosts, bad input.

The FMU is built once per session into a temporary folder (about 2 s, tests/conftest.py)."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

import fmpy
from fmpy.fmi1 import FMICallException  # noqa: E402

from nhfmu.dynamics import integrate  # noqa: E402
from nhfmu.fmu_build import UNIT_EXPONENTS, fmi_headers, variables_table_markdown  # noqa: E402
from nhfmu.model import Column  # noqa: E402
from nhfmu.parameters import PARAMETER_SPECS, default_parameters  # noqa: E402
from nhfmu.simulation import (OUTPUTS, FastColumn, Simulation, SimulationError, compile_core,  # noqa: E402
                              fmu_variables)

import ctypes  # noqa: E402

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, \
    fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p


class Instance:
    """One FMU instance through fmpy's low-level FMU2Slave, with its log messages collected."""

    def __init__(self, fmu_path, name="instance", unzip=None):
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
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=cb, loggingOn=True)
        self.time = 0.0

    def initialize(self, start=None, integers=None):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in (start or {}).items():
            self.fmu.setReal([self.vr[name]], [value])
        for name, value in (integers or {}).items():
            self.fmu.setInteger([self.vr[name]], [value])
        self.fmu.exitInitializationMode()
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

    def text(self):
        return "\n".join(m for _, _, m in self.messages)

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()


@pytest.fixture(scope="session")
def reference_100():
    """theta, X, omega at 100 s of the default case, both constraints, DOP853 at rtol 1e-12."""
    out = {}
    for code, name in ((1, "skate"), (2, "violin")):
        tr = integrate(default_parameters(2, constraint=name), 100.0, rtol=1e-12, atol=1e-14, t_eval=[100.0])
        out[code] = tr.y[-1]
    return out


# --- the stepper and its generated right-hand side ----------------------------------------------
@pytest.mark.parametrize("N", [1, 2, 3, 4])
@pytest.mark.parametrize("constraint", ["skate", "violin"])
def test_fast_rhs_matches_column(N, constraint):
    rng = np.random.default_rng(N)
    p = default_parameters(N, constraint=constraint, beta0=0.2, ce=0.7, ctL=0.4, crL=0.2, MX=0.5,
                           loading="spring", K=30.0, Delta=0.1)
    column = Column(p)
    fast = FastColumn(column)
    core = compile_core(fast)
    for _ in range(3):
        y = rng.normal(size=2 * N + 1) * 0.5
        Q = column.generalized_input(rng.normal(), rng.normal(size=N))
        z = list(y) + [0.0, 0.0]
        ref = column.state_derivative(y, Q)
        obs = column.observe(y, Q)
        scale = np.abs(ref).max()
        for d in (fast.deriv(z, Q.tolist()), core(z, Q.tolist(), False)):
            assert np.abs(np.array(d[: 2 * N + 1]) - ref).max() <= 1e-11 * scale
            assert d[-2] == pytest.approx(obs["dissipation"], rel=1e-11)
            assert d[-1] == pytest.approx(Q @ obs["qdot"], rel=1e-11)
        o = core(z, Q.tolist(), True)
        for key in ("p", "xL", "yL", "E_kin", "E_pot"):
            assert o[key] == pytest.approx(obs[key], rel=1e-10, abs=1e-12), key
        assert o["constraint_residual"] < 1e-14
        flat = core(z, Q.tolist(), 2)
        expected = []
        for base, _, _, per_bar in OUTPUTS:
            expected += list(o[base]) if per_bar else [o[base]]
        assert flat == expected


def test_stepper_accuracy_and_step_independence(reference_100):
    for code, name in ((1, "skate"), (2, "violin")):
        ends = []
        for dt in (0.001, 0.01, 0.1):
            sim = Simulation(default_parameters(2, constraint=name))
            for i in range(1, int(round(100 / dt)) + 1):
                sim.advance(i * dt)
            ends.append(sim.state_vector()[:5])
        for e in ends:
            assert np.abs(e - reference_100[code]).max() < 1e-5
        assert np.abs(ends[0] - ends[2]).max() < 1e-12  # free-running integrator: only sampling differs


def test_stepper_state_restore_is_bit_identical():
    sim = Simulation(default_parameters(2))
    sim.advance(3.0)
    snap = sim.get_state()
    sim.set_inputs(0.5, [0.1, 0.0])
    sim.advance(7.5)
    a = sim.state_vector()
    sim.set_state(snap)
    sim.set_inputs(0.5, [0.1, 0.0])
    sim.advance(7.5)
    assert np.array_equal(a, sim.state_vector())


# --- the FMU's modelDescription ---------------------------------------------------------------------
def test_validate_fmu_reports_no_problems(fmu_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_path)) == []


def test_model_description_is_complete(fmu_path):
    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        names = z.namelist()
    assert "resources/nhfmu/simulation.py" in names and "resources/nhfmu/parameters.py" in names
    assert root.get("generationTool").startswith("nhfmu") and root.get("author") and root.get("license") == "MIT"
    assert root.get("version")
    exp = root.find("DefaultExperiment")
    assert float(exp.get("stopTime")) == 200.0 and float(exp.get("stepSize")) == 0.01
    units = {u.get("name"): u for u in root.find("UnitDefinitions")}
    for name, u in units.items():
        base = u.find("BaseUnit")
        assert {k: int(v) for k, v in base.attrib.items()} == UNIT_EXPONENTS[name]
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true" and cs.get("canHandleVariableCommunicationStepSize") == "true"
    variables = root.find("ModelVariables").findall("ScalarVariable")
    info = {v.name: v for v in fmu_variables(2)}
    assert [sv.get("name") for sv in variables] == list(info)
    outputs = []
    for index, sv in enumerate(variables, start=1):
        v = info[sv.get("name")]
        assert sv.get("description"), v.name
        real = sv.find("Real")
        if real is not None:
            assert real.get("unit") in units, v.name  # a unit on every Real (rtol: "1")
        if v.causality == "output":
            outputs.append(str(index))
        if v.causality == "parameter":
            assert sv.get("variability") == ("tunable" if v.spec.tunable else "fixed")
    assert {u.get("name") for u in units.values()} >= {"m", "kg", "rad", "N", "J", "N.m/rad"}
    ms = root.find("ModelStructure")
    assert [u.get("index") for u in ms.find("Outputs")] == outputs
    assert [u.get("index") for u in ms.find("InitialUnknowns")] == outputs
    tunable = {sv.get("name") for sv in variables if sv.get("variability") == "tunable"}
    assert tunable == {"F", "K", "Delta", "ce", "ci", "ctL", "crL"}
    assert "N" not in {sv.get("name") for sv in variables if sv.get("causality") == "parameter"}


def test_variables_table_is_generated_from_the_description():
    table = variables_table_markdown(2)
    for spec in PARAMETER_SPECS:
        if spec.name != "N":
            assert f"`{spec.name}[1]`" in table if spec.per_bar else f"`{spec.name}`" in table
    assert "`theta[2]`" in table and "`torque[1]`" in table and "| N.m/rad |" in table
    readme = Path(__file__).resolve().parents[1] / "README.md"
    assert table in readme.read_text(), "README.md: regenerate the variables table (variables_table_markdown)"


# --- fmpy: simulate_fmu ---------------------------------------------------------------------------------
def test_default_simulation_reproduces_the_limit_cycle(fmu_path):
    res = fmpy.simulate_fmu(str(fmu_path))  # the DefaultExperiment: 200 s, step 0.01 s
    assert res["time"][-1] == pytest.approx(200.0) and len(res) > 500
    ref = integrate(default_parameters(2), 200.0, rtol=1e-12, atol=1e-14, t_eval=[100.0, 200.0])
    assert abs(res["theta[1]"][-1] - ref.y[-1, 0]) < 1e-5 and abs(res["theta[2]"][-1] - ref.y[-1, 1]) < 1e-5
    # a limit cycle: the late amplitude of theta_1 is finite and settled
    late = res["theta[1]"][res["time"] > 150]
    mid = res["theta[1]"][(res["time"] > 100) & (res["time"] <= 150)]
    assert 0.1 < late.max() < 3 and abs(late.max() - mid.max()) < 1e-2
    assert np.all(res["constraint_residual"] < 1e-12)


@pytest.mark.parametrize("code", [1, 2])
def test_accuracy_against_tight_reference(fmu_path, reference_100, code):
    for dt in (0.01, 0.1):
        res = fmpy.simulate_fmu(str(fmu_path), stop_time=100.0, output_interval=dt, step_size=dt,
                                start_values={"constraint": code})
        got = np.array([res["theta[1]"][-1], res["theta[2]"][-1], res["X"][-1], res["omega[1]"][-1],
                        res["omega[2]"][-1]])
        assert np.abs(got - reference_100[code]).max() < 1e-5, (code, dt)


def test_start_values_torque_input_and_energy_ledger(fmu_path):
    start = {"theta_start[1]": 0.1, "omega_start[2]": -0.05, "X_start": 0.2, "ce": 0.3, "ctL": 0.2, "F": 60.0}
    t = np.linspace(0, 20, 3)
    signal = np.array(list(zip(t, np.full(3, 0.4), np.full(3, -0.7))),
                      dtype=[("time", float), ("torque[1]", float), ("F_in", float)])
    res = fmpy.simulate_fmu(str(fmu_path), stop_time=20.0, output_interval=0.01, start_values=start, input=signal)
    assert res["theta[1]"][0] == pytest.approx(0.1) and res["omega[2]"][0] == pytest.approx(-0.05)
    assert res["X"][0] == pytest.approx(0.2)
    p = default_parameters(2).replace({"ce": 0.3, "ctL": 0.2, "F": 60.0})
    ref = integrate(p, 20.0, y0=[0.1, 0.0, 0.2, 0.01, -0.05], rtol=1e-12, atol=1e-14, t_eval=[20.0],
                    inputs=lambda t: (-0.7, [0.4, 0.0]))
    assert abs(res["theta[1]"][-1] - ref.y[-1, 0]) < 1e-6 and abs(res["W_in"][-1] - ref.W_in[-1]) < 1e-6
    assert res["W_in"][-1] != 0.0 and res["E_diss"][-1] > 0.0
    ledger = res["E_kin"] + res["E_pot"] + res["E_diss"] - res["W_in"]
    assert np.abs(ledger - ledger[0]).max() < 1e-6 * max(1.0, np.abs(res["E_pot"]).max())


# --- low-level fmpy: tunables, state, reset, instances, bad input -----------------------------------
def test_tunable_change_mid_run_restarts_and_matches_reference(fmu_path):
    inst = Instance(fmu_path).initialize()
    inst.step(0.01, 1000)
    inst.set(F=70.0, ci=1.0)
    inst.step(0.01, 1000)
    theta = inst.get("theta[1]", "theta[2]")
    assert "restarted at t = 10" in inst.text() and "F = 83.9718 -> 70" in inst.text()
    assert "initialized NonholonomicColumn_N2" in inst.text()
    inst.close()
    p = default_parameters(2)
    first = integrate(p, 10.0, rtol=1e-12, atol=1e-14, t_eval=[10.0])
    second = integrate(p.replace({"F": 70.0, "ci": 1.0}), 10.0, y0=first.y[-1], rtol=1e-12, atol=1e-14,
                       t_eval=[10.0])
    assert np.abs(np.array(theta) - second.y[-1, :2]).max() < 1e-6


def test_get_set_state_is_bit_identical_and_serializable(fmu_path):
    inst = Instance(fmu_path).initialize()
    names = ("theta[1]", "theta[2]", "omega[1]", "p", "E_diss")
    inst.step(0.01, 300)
    state = inst.fmu.getFMUstate()
    t_saved = inst.time
    first = inst.step(0.013, 200, record=names)  # variable communication step after the save
    inst.fmu.setFMUstate(state)
    inst.time = t_saved
    again = inst.step(0.013, 200, record=names)
    assert first == again
    blob = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    restored = inst.fmu.deSerializeFMUstate(blob)
    inst.fmu.setFMUstate(restored)
    inst.time = t_saved
    assert inst.step(0.013, 200, record=names) == first
    inst.fmu.freeFMUstate(restored)
    inst.close()


def test_reset_returns_to_start_values(fmu_path):
    inst = Instance(fmu_path).initialize(start={"omega_start[1]": 0.03})
    start = inst.get("omega[1]", "theta[1]", "E_kin")
    inst.step(0.05, 40)
    assert inst.get("omega[1]")[0] != start[0]
    inst.fmu.reset()
    inst.initialize()
    assert inst.get("omega[1]", "theta[1]")[0] == pytest.approx(0.01)  # the default again
    inst.fmu.reset()
    inst.initialize(start={"omega_start[1]": 0.03})
    assert inst.get("omega[1]", "theta[1]", "E_kin") == start
    inst.close()


def test_two_instances_are_independent(fmu_path):
    a = Instance(fmu_path, "a").initialize()
    b = Instance(fmu_path, "b", unzip=a.unzip).initialize(start={"F": 60.0, "omega_start[1]": 0.02})
    for _ in range(300):
        a.step(0.01)
        b.step(0.02)
    ra, rb = a.get("theta[1]", "X"), b.get("theta[1]", "X")
    a.close()
    b.close()
    solo = Instance(fmu_path, "solo").initialize()
    solo.step(0.01, 300)
    assert solo.get("theta[1]", "X") == ra
    solo.close()
    assert ra != rb


@pytest.mark.parametrize("name, value, words", [
    ("m[1]", -1.0, ">= 0"), ("k[2]", 0.0, "> 0"), ("beta0", 2.0, "< 1.5708"), ("l[1]", float("nan"), "> 0"),
    ("ci", -0.5, ">= 0"), ("rtol", 0.0, ">= 1e-14"),
])
def test_bad_parameter_is_refused_with_error_naming_it(fmu_path, name, value, words):
    inst = Instance(fmu_path)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    with pytest.raises(FMICallException, match="status 3"):
        inst.fmu.setReal([inst.vr[name]], [value])
    msg = inst.text()
    assert name in msg and "allowed" in msg and words in msg
    inst.fmu.exitInitializationMode()  # the instance lives on, with the previous (valid) value
    inst.step(0.01, 5)
    assert math.isfinite(inst.get("theta[1]")[0])
    inst.close()


def test_inconsistent_parameters_refused_at_initialization(fmu_path):
    inst = Instance(fmu_path)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.fmu.setInteger([inst.vr["loading"]], [2])
    inst.fmu.setReal([inst.vr["K"]], [0.0])
    with pytest.raises(FMICallException, match="status 3"):
        inst.fmu.exitInitializationMode()
    assert "K" in inst.text() and "K > 0 for spring loading" in inst.text()
    with pytest.raises(FMICallException, match="status 2"):  # discard: no simulation to step
        inst.fmu.doStep(0.0, 0.01)
    assert inst.fmu.getBooleanStatus(3)  # fmi2Terminated
    inst.close()
    with pytest.raises(FMICallException):
        fmpy.simulate_fmu(str(fmu_path), stop_time=1.0, start_values={"loading": 2, "K": -1.0},
                          logger=lambda *a: None)
    with pytest.raises(FMICallException):
        fmpy.simulate_fmu(str(fmu_path), stop_time=1.0, start_values={"constraint": 3}, logger=lambda *a: None)


def test_bad_changes_mid_run_keep_the_instance(fmu_path):
    inst = Instance(fmu_path).initialize()
    inst.step(0.01, 10)
    with pytest.raises(FMICallException, match="status 3"):
        inst.set(ce=-1.0)  # refused at once; the old value stays
    assert inst.get("ce")[0] == 0.0 and "ce" in inst.text()
    with pytest.raises(FMICallException, match="status 3"):
        inst.set(**{"m[1]": 2.0})  # fixed after initialization
    assert "fixed" in inst.text()
    with pytest.raises(FMICallException, match="status 2"):
        inst.fmu.doStep(inst.time, -0.01)  # non-positive step: discarded
    assert "step size" in inst.text()
    inst.step(0.01, 10)  # still alive
    assert math.isfinite(inst.get("theta[1]")[0])
    inst.close()


def test_integrator_failure_discards_and_terminates(fmu_path):
    inst = Instance(fmu_path).initialize()
    inst.step(0.01, 10)
    inst.set(F=1e300)  # valid but absurd: the state overflows, the step size underflows
    with pytest.raises(FMICallException, match="status 2"):
        inst.fmu.doStep(inst.time, 0.01)
    assert "terminated" in inst.text()
    assert inst.fmu.getBooleanStatus(3)  # fmi2Terminated: a master stops here (no hang)
    assert inst.fmu.getRealStatus(2) == pytest.approx(0.1)  # fmi2LastSuccessfulTime
    inst.close()
    # fmpy.simulate_fmu stops at the failure (fmi2Terminated) and returns what it has: no hang, no NaN
    res = fmpy.simulate_fmu(str(fmu_path), stop_time=5.0, output_interval=0.01, logger=lambda *a: None,
                            start_values={"F": 1e300})
    assert len(res) <= 2 and np.all(np.isfinite(res["theta[1]"]))


def test_singular_start_refused(fmu_path):
    inst = Instance(fmu_path)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(**{"theta_start[2]": math.pi / 2})  # the skate across the guide: Xdot undefined
    with pytest.raises(FMICallException, match="status 3"):
        inst.fmu.exitInitializationMode()
    assert "cannot be solved for Xdot" in inst.text()
    inst.close()


# --- a non-Python host ---------------------------------------------------------------------------
def test_c_host_without_ld_preload_matches_fmpy(fmu_path, tmp_path):
    import shutil

    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None or not (fmi_headers() / "fmi2Functions.h").exists():
        pytest.skip("no C compiler or FMI headers")
    host = tmp_path / "fmu_host"
    src = Path(__file__).resolve().parent / "c_host" / "fmu_host.c"
    subprocess.run([gcc, "-O2", f"-I{fmi_headers()}", str(src), "-o", str(host), "-ldl"], check=True)
    unzip = tmp_path / "fmu"
    with zipfile.ZipFile(fmu_path) as z:
        z.extractall(unzip)
    md = fmpy.read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = ["theta[1]", "theta[2]", "omega[1]", "X", "p", "E_kin", "E_diss"]
    settings = {"omega_start[1]": 0.02, "F": 80.0}
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}  # no LD_PRELOAD, no PYTHONPATH/PYTHONHOME
    run = subprocess.run([str(host), str(unzip), md.coSimulation.modelIdentifier, md.guid, "20", "0.01",
                          ",".join(str(vr[n]) for n in names)] + [f"{vr[k]}={v!r}" for k, v in settings.items()],
                         capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    c_rows = np.array([[float(x) for x in line.split(",")] for line in run.stdout.split()])
    res = fmpy.simulate_fmu(str(fmu_path), stop_time=20.0, output_interval=0.01, start_values=settings,
                            output=names)
    assert c_rows.shape == (len(res), len(names) + 1)
    assert np.abs(c_rows[:, 0] - res["time"]).max() < 1e-9
    for j, n in enumerate(names, start=1):
        assert np.abs(c_rows[:, j] - res[n]).max() < 1e-9, n
    # the embedded interpreter imported the copy of nhfmu inside the FMU's resources
    assert f"nhfmu from {unzip}/resources" in run.stderr
