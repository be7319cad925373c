"""The NonholonomicColumn FMU (pythonfmu): build, validation, accuracy, state, hosts, bad input.

The FMU is built once per session into a temporary folder (about 2 s, tests/conftest.py)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from nhfmu.errors import FmuError
from nhfmu.fmu.hosting.host import FmuInstance
from nhfmu.fmu.model_description import UNIT_EXPONENTS
from nhfmu.fmu.python.fmus import variables_table_markdown
from nhfmu.fmu.variables import fmu_variables
from nhfmu.physics.dynamics import integrate
from nhfmu.physics.parameters import PARAMETER_SPECS, default_parameters

from .. import tolerances
from .conftest import assert_huge_load_from_the_start_is_refused


def steps(inst, h, n, record=None):
    """n communication steps of size h; the Real variables ``record`` after each (a list of
    lists)."""
    rows = []
    for _ in range(n):
        inst.step(h)
        if record:
            rows.append(inst.get(record).tolist())
    return rows


# --- the FMU's modelDescription ------------------------------------------------------------------
def test_validate_fmu_reports_no_problems(fmu_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_path)) == []


def test_model_description_is_complete(fmu_path):
    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        names = z.namelist()
    assert (
        "resources/nhfmu/fmu/stepping/compiled_stepper.py" in names
        and "resources/nhfmu/physics/parameters.py" in names
    )
    assert (
        root.get("generationTool").startswith("nhfmu")
        and root.get("author")
        and root.get("license") == "MIT"
    )
    assert root.get("version")
    exp = root.find("DefaultExperiment")
    assert float(exp.get("stopTime")) == 200.0 and float(exp.get("stepSize")) == 0.01
    units = {u.get("name"): u for u in root.find("UnitDefinitions")}
    for name, u in units.items():
        base = u.find("BaseUnit")
        assert {k: int(v) for k, v in base.attrib.items()} == UNIT_EXPONENTS[name]
    cs = root.find("CoSimulation")
    assert (
        cs.get("canGetAndSetFMUstate") == "true"
        and cs.get("canHandleVariableCommunicationStepSize") == "true"
    )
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
    assert {u.get("name") for u in units.values()} >= {
        "m",
        "kg",
        "rad",
        "N",
        "J",
        "N.m/rad",
    }
    ms = root.find("ModelStructure")
    assert [u.get("index") for u in ms.find("Outputs")] == outputs
    assert [u.get("index") for u in ms.find("InitialUnknowns")] == outputs
    tunable = {sv.get("name") for sv in variables if sv.get("variability") == "tunable"}
    assert tunable == {"F", "K", "Delta", "ce", "ci", "ctL", "crL"}
    assert "N" not in {sv.get("name") for sv in variables if sv.get("causality") == "parameter"}


#: SI definitions (BIPM, The International System of Units, 9th ed., Tables 2 and 4), written here
#: independently of nhfmu.fmu.model_description.UNIT_EXPONENTS: base units, and derived ones in base
#: units. FMI 2.0 keeps rad as a base unit of its own.
SI_DEFINITIONS = {
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},  # newton = kg m s^-2
    "J": {"kg": 1, "m": 2, "s": -2},  # joule = N m
    "W": {"kg": 1, "m": 2, "s": -3},  # watt = J / s
}


def _si_exponents(unit: str) -> dict:
    """The base-unit exponents of a unit written as FMI names like 'N.m.s/rad' or 'kg.m2'."""
    import re

    if unit == "1":
        return {}
    total: dict[str, int] = {}
    numerator, *denominators = unit.split("/")
    for sign, part in [(1, numerator)] + [(-1, d) for d in denominators]:
        if part == "1":  # "1/s"
            continue
        for factor in part.split("."):
            name, power = re.fullmatch(r"([A-Za-z]+)(\d*)", factor).groups()
            for base, e in SI_DEFINITIONS[name].items():
                total[base] = total.get(base, 0) + sign * int(power or 1) * e
    return {base: e for base, e in total.items() if e}


def test_unit_definitions_are_the_si_ones(fmu_path):
    """Every unit of the modelDescription against the SI definitions (not against the table it was
    written from), and the units of the physics agree: F X and k theta^2 are energies (J, with rad
    as FMI's base unit counted in), c_i omega is a torque, c_e v per length a force."""
    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    declared = {
        u.get("name"): {k: int(v) for k, v in u.find("BaseUnit").attrib.items()}
        for u in root.find("UnitDefinitions")
    }
    assert declared and all(declared[name] == _si_exponents(name) for name in declared), {
        name: (declared[name], _si_exponents(name))
        for name in declared
        if declared[name] != _si_exponents(name)
    }
    assert set(UNIT_EXPONENTS) >= set(declared)
    assert all(UNIT_EXPONENTS[name] == _si_exponents(name) for name in UNIT_EXPONENTS)
    units = {spec.name: spec.unit for spec in PARAMETER_SPECS}

    def times(*names):
        out: dict[str, int] = {}
        for name in names:
            for base, e in _si_exponents(name).items():
                out[base] = out.get(base, 0) + e
        return {base: e for base, e in out.items() if e}

    assert times(units["F"], units["Delta"]) == times("J")
    assert times(units["K"], "m", "m") == times("J")
    assert times(units["k"], "rad", "rad") == times("J", "rad")
    assert times(units["ci"], "rad/s") == times("N.m")
    assert times(units["ce"], "m/s", "m") == times("N")
    assert times(units["IrL"], "rad/s", "rad/s") == times("J", "rad", "rad")


def test_variables_table_is_generated_from_the_description():
    table = variables_table_markdown(2)
    for spec in PARAMETER_SPECS:
        if spec.name != "N":
            assert f"`{spec.name}[1]`" in table if spec.per_bar else f"`{spec.name}`" in table
    assert "`theta[2]`" in table and "`torque[1]`" in table and "| N.m/rad |" in table
    page = Path(__file__).resolve().parents[2] / "docs" / "using-the-fmus.md"
    assert table in page.read_text(), (
        "docs/using-the-fmus.md: regenerate the variables table (variables_table_markdown)"
    )


# --- fmpy: simulate_fmu --------------------------------------------------------------------------
def test_default_simulation_reproduces_the_limit_cycle(fmu_path):
    res = fmpy.simulate_fmu(str(fmu_path))  # the DefaultExperiment: 200 s, step 0.01 s
    assert res["time"][-1] == pytest.approx(200.0) and len(res) > 500
    ref = integrate(default_parameters(2), 200.0, rtol=1e-12, atol=1e-14, t_eval=[100.0, 200.0])
    assert (
        abs(res["theta[1]"][-1] - ref.y[-1, 0]) < 1e-5
        and abs(res["theta[2]"][-1] - ref.y[-1, 1]) < 1e-5
    )
    # a limit cycle: the late amplitude of theta_1 is finite and settled
    late = res["theta[1]"][res["time"] > 150]
    mid = res["theta[1]"][(res["time"] > 100) & (res["time"] <= 150)]
    assert 0.1 < late.max() < 3 and abs(late.max() - mid.max()) < 1e-2
    assert np.all(res["constraint_residual"] < 1e-12)


DEFAULT_RUN = """
import json, sys
import numpy as np
from nhfmu.fmu.python.fmus import build_fmu
from nhfmu.fmu.hosting.ensemble import simulate
from nhfmu.fmu.hosting.host import model_description

N = int(sys.argv[1])
fmu = sys.argv[3] if len(sys.argv) > 3 else build_fmu(N, out=sys.argv[2])
start_F = next(v.start for v in model_description(fmu).modelVariables if v.name == "F")
res = simulate(fmu)  # no start values: the defaults, over the DefaultExperiment
theta = np.array([res[f"theta[{i}]"] for i in range(1, N + 1)])
print(json.dumps(dict(
    start_F=float(start_F), t_end=float(res["time"][-1]), finite=bool(np.isfinite(theta).all()),
    max_theta=float(np.abs(theta).max()), X_end=float(res["X"][-1]),
    early=float(np.abs(theta[:, res["time"] <= 50]).max()),
    late=float(np.abs(theta[:, res["time"] >= 150]).max()),
    residual=float(res["constraint_residual"].max()),
)))
"""


def test_defaults_of_1_to_6_bars_run_the_default_experiment(fmu_path, fmu_column_n3, tmp_path):
    """simulate_fmu with no start values for N = 1 ... 6 (the N = 2 load on three bars diverged at
    t = 4.5 s): the 200 s of the DefaultExperiment, finite, bounded, moving; past the flutter load
    the oscillation grows (N >= 3) or has settled on the paper's limit cycle (N = 2)."""
    from concurrent.futures import ThreadPoolExecutor

    from nhfmu.physics.parameters import default_load

    script = tmp_path / "default_run.py"
    script.write_text(DEFAULT_RUN)
    built = {2: fmu_path, 3: fmu_column_n3}

    def run(N):
        args = [sys.executable, str(script), str(N), str(tmp_path)]
        args += [str(built[N])] if N in built else []
        out = subprocess.run(args, capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr[-3000:]
        return N, json.loads(out.stdout.strip().splitlines()[-1])

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = dict(pool.map(run, [6, 5, 4, 3, 2, 1]))
    for N, r in results.items():
        assert r["start_F"] == default_load(N), N
        assert r["t_end"] == pytest.approx(200.0) and r["finite"], (N, r)
        assert 1e-3 < r["max_theta"] < 1.0 and abs(r["X_end"]) < 10.0, (N, r)
        assert r["residual"] < 1e-12, (N, r)
    # N = 1 at beta0 = 0: a_1 = l_1 sin(beta0) = 0, the block does not move; up to the rounding of
    # Xdot's terms, which C contracted into FMAs keeps (~1e-20 a step), over the run's 20,000 steps
    assert abs(results[1]["X_end"]) <= tolerances.rounding(1.0, operations=20_000)
    assert results[1]["late"] < 0.1 * results[1]["early"]
    assert results[2]["late"] == pytest.approx(results[2]["early"], rel=0.1)
    for N in (3, 4, 5, 6):
        assert results[N]["late"] > 1.3 * results[N]["early"], (N, results[N])


@pytest.mark.parametrize("code", [1, 2])
def test_accuracy_against_tight_reference(fmu_path, reference_100, code):
    for dt in (0.01, 0.1):
        res = fmpy.simulate_fmu(
            str(fmu_path),
            stop_time=100.0,
            output_interval=dt,
            step_size=dt,
            start_values={"constraint": code},
        )
        got = np.array(
            [
                res["theta[1]"][-1],
                res["theta[2]"][-1],
                res["X"][-1],
                res["omega[1]"][-1],
                res["omega[2]"][-1],
            ]
        )
        assert np.abs(got - reference_100[code]).max() < 1e-5, (code, dt)


def test_start_values_torque_input_and_energy_ledger(fmu_path):
    start = {
        "theta_start[1]": 0.1,
        "omega_start[2]": -0.05,
        "X_start": 0.2,
        "ce": 0.3,
        "ctL": 0.2,
        "F": 60.0,
    }
    t = np.linspace(0, 20, 3)
    signal = np.array(
        list(zip(t, np.full(3, 0.4), np.full(3, -0.7), strict=False)),
        dtype=[("time", float), ("torque[1]", float), ("F_in", float)],
    )
    res = fmpy.simulate_fmu(
        str(fmu_path), stop_time=20.0, output_interval=0.01, start_values=start, input=signal
    )
    assert res["theta[1]"][0] == pytest.approx(0.1) and res["omega[2]"][0] == pytest.approx(-0.05)
    assert res["X"][0] == pytest.approx(0.2)
    p = default_parameters(2).replace({"ce": 0.3, "ctL": 0.2, "F": 60.0})
    ref = integrate(
        p,
        20.0,
        y0=[0.1, 0.0, 0.2, 0.01, -0.05],
        rtol=1e-12,
        atol=1e-14,
        t_eval=[20.0],
        inputs=lambda t: (-0.7, [0.4, 0.0]),
    )
    assert (
        abs(res["theta[1]"][-1] - ref.y[-1, 0]) < 1e-6
        and abs(res["W_in"][-1] - ref.W_in[-1]) < 1e-6
    )
    assert res["W_in"][-1] != 0.0 and res["E_diss"][-1] > 0.0
    ledger = res["E_kin"] + res["E_pot"] + res["E_diss"] - res["W_in"]
    assert np.abs(ledger - ledger[0]).max() < 1e-6 * max(1.0, np.abs(res["E_pot"]).max())


def test_hinge_torques_hold_the_column_where_statics_says(fmu_column_n3):
    """Three bars, no load, torques at hinges 2 and 3: the column at rest with
    k_i (theta_i - theta_(i-1)) = torque[i] (each torque turns bar i against bar i-1, the block for
    i = 1; from the virtual work sum torque[i] (dtheta_i - dtheta_(i-1))) is an equilibrium, so an
    FMU started there stays there. Mapping torque[i] to bar i alone (Q = tau) would leave bar 2
    with an unbalanced torque[3] and set it moving at once."""
    from nhfmu.fmu.hosting.host import FmuInstance

    k = default_parameters(3).k
    torque = [0.0, 0.02, -0.01]
    theta = np.cumsum([t / ki for t, ki in zip(torque, k, strict=True)])
    start = {"F": 0.0, "rtol": 1e-10}
    start.update({f"theta_start[{i}]": theta[i - 1] for i in (1, 2, 3)})
    start.update({f"omega_start[{i}]": 0.0 for i in (1, 2, 3)})
    start.update({f"torque[{i}]": torque[i - 1] for i in (1, 2, 3)})
    inst = FmuInstance(fmu_column_n3).initialize(start)
    steps(inst, 0.05, 40)
    held = inst.get(["theta[1]", "theta[2]", "theta[3]", "omega[1]", "omega[2]", "omega[3]"])
    W_in = inst.get(["W_in"])[0]
    inst.close()
    np.testing.assert_allclose(held[:3], theta, atol=1e-12)
    np.testing.assert_allclose(held[3:], 0.0, atol=1e-12)
    assert abs(W_in) < 1e-12
    # and away from that equilibrium the same torques do move it (the check above can fail)
    moved = FmuInstance(fmu_column_n3).initialize({**start, "theta_start[3]": theta[1]})
    steps(moved, 0.05, 40)
    assert abs(moved.get(["theta[3]"])[0] - theta[1]) > 1e-4
    moved.close()


def test_F_in_adds_to_the_dead_load_in_the_reaction(fmu_path):
    """The straight column at rest stays at rest under any load (beta0 = 0), with the reaction
    p = F + F_in (the X-row: -F + p a_X = F_in, a_X = 1): F_in compresses the column like F."""
    from nhfmu.fmu.hosting.host import FmuInstance

    start = {"F": 60.0, "F_in": 7.5, "omega_start[1]": 0.0, "omega_start[2]": 0.0}
    inst = FmuInstance(fmu_path).initialize(start)
    steps(inst, 0.01, 3)
    p, theta1, W_in = inst.get(["p", "theta[1]", "W_in"])
    inst.close()
    assert p == pytest.approx(67.5, rel=1e-12) and theta1 == 0.0 and W_in == 0.0


# --- low-level fmpy: tunables, state, reset, instances, bad input --------------------------------
def test_tunable_change_mid_run_restarts_and_matches_reference(fmu_path):
    inst = FmuInstance(fmu_path, logging=True).initialize()
    steps(inst, 0.01, 1000)
    inst.set({"F": 70.0, "ci": 1.0})
    steps(inst, 0.01, 1000)
    theta = inst.get(["theta[1]", "theta[2]"]).tolist()
    assert "restarted at t = 10" in inst.text() and "F = 83.9718 -> 70" in inst.text()
    assert "initialized NonholonomicColumn_N2" in inst.text()
    inst.close()
    p = default_parameters(2)
    first = integrate(p, 10.0, rtol=1e-12, atol=1e-14, t_eval=[10.0])
    second = integrate(
        p.replace({"F": 70.0, "ci": 1.0}),
        10.0,
        y0=first.y[-1],
        rtol=1e-12,
        atol=1e-14,
        t_eval=[10.0],
    )
    assert np.abs(np.array(theta) - second.y[-1, :2]).max() < 1e-6


#: each tunable parameter changed mid-run (spring loading for K and Delta)
MID_RUN_CHANGES = {
    "F": ({}, 70.0),
    "ci": ({}, 0.5),
    "ce": ({}, 2.0),
    "ctL": ({}, 3.0),
    "crL": ({}, 3.0),
    "K": ({"loading": "spring", "K": 80.0, "Delta": 1.0}, 120.0),
    "Delta": ({"loading": "spring", "K": 80.0, "Delta": 1.0}, 0.8),
}


@pytest.mark.parametrize("name", MID_RUN_CHANGES)
def test_every_tunable_changed_mid_run_takes_effect(fmu_path, name):
    """Each tunable parameter set between two steps at t = 5 s: the FMU continues as the reference
    integration restarted at 5 s with the new value (to 1e-7), and visibly not as without it."""
    from nhfmu.fmu.hosting.host import FmuInstance
    from nhfmu.physics.parameters import TUNABLE

    assert set(MID_RUN_CHANGES) == set(TUNABLE)
    base, value = MID_RUN_CHANGES[name]
    params = default_parameters(2).replace(base)
    inst = FmuInstance(fmu_path).initialize({**params.coded(), "rtol": 1e-11})
    steps(inst, 0.05, 100)
    inst.set({name: value})
    steps(inst, 0.05, 100)
    names = ["theta[1]", "theta[2]", "X", "omega[1]", "omega[2]"]
    got = inst.get(names)
    inst.close()
    first = integrate(params, 5.0, rtol=1e-12, atol=1e-14, t_eval=[5.0])
    changed, unchanged = (
        integrate(p, 5.0, y0=first.y[-1], rtol=1e-12, atol=1e-14, t_eval=[5.0]).y[-1]
        for p in (params.replace({name: value}), params)
    )
    assert np.abs(got - changed).max() < 1e-7, (got, changed)
    assert np.abs(changed - unchanged).max() > 1e-4  # the change matters here


def test_get_set_state_is_bit_identical_and_serializable(fmu_path):
    inst = FmuInstance(fmu_path, logging=True).initialize()
    names = ("theta[1]", "theta[2]", "omega[1]", "p", "E_diss")
    steps(inst, 0.01, 300)
    state = inst.fmu.getFMUstate()
    t_saved = inst.time
    first = steps(inst, 0.013, 200, names)  # variable communication step after the save
    inst.fmu.setFMUstate(state)
    inst.time = t_saved
    again = steps(inst, 0.013, 200, names)
    assert first == again
    blob = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    restored = inst.fmu.deSerializeFMUstate(blob)
    inst.fmu.setFMUstate(restored)
    inst.time = t_saved
    assert steps(inst, 0.013, 200, names) == first
    inst.fmu.freeFMUstate(restored)
    inst.close()


def test_reset_returns_to_start_values(fmu_path):
    inst = FmuInstance(fmu_path, logging=True).initialize({"omega_start[1]": 0.03})
    start = inst.get(["omega[1]", "theta[1]", "E_kin"]).tolist()
    steps(inst, 0.05, 40)
    assert inst.get(["omega[1]"]).tolist()[0] != start[0]
    inst.initialize()  # fmi2Reset first
    assert inst.get(["omega[1]", "theta[1]"]).tolist()[0] == pytest.approx(
        0.01
    )  # the default again
    inst.initialize({"omega_start[1]": 0.03})
    assert inst.get(["omega[1]", "theta[1]", "E_kin"]).tolist() == start
    inst.close()


def test_two_instances_are_independent(fmu_path):
    a = FmuInstance(fmu_path, "a", logging=True).initialize()
    b = FmuInstance(fmu_path, "b", logging=True).initialize({"F": 60.0, "omega_start[1]": 0.02})
    for _ in range(300):
        a.step(0.01)
        b.step(0.02)
    ra, rb = a.get(["theta[1]", "X"]).tolist(), b.get(["theta[1]", "X"]).tolist()
    a.close()
    b.close()
    solo = FmuInstance(fmu_path, "solo", logging=True).initialize()
    steps(solo, 0.01, 300)
    assert solo.get(["theta[1]", "X"]).tolist() == ra
    solo.close()
    assert ra != rb


@pytest.mark.parametrize(
    "name, value, words",
    [
        ("m[1]", -1.0, ">= 0"),
        ("k[2]", 0.0, "> 0"),
        ("beta0", 2.0, "< 1.5708"),
        ("l[1]", float("nan"), "> 0"),
        ("ci", -0.5, ">= 0"),
        ("rtol", 0.0, ">= 1e-14"),
    ],
)
def test_bad_parameter_is_refused_with_error_naming_it(fmu_path, name, value, words):
    inst = FmuInstance(fmu_path, logging=True)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    with pytest.raises(FMICallException, match="status 3"):
        inst.fmu.setReal([inst.vr[name]], [value])
    msg = inst.text()
    assert name in msg and "allowed" in msg and words in msg
    inst.fmu.exitInitializationMode()  # the instance lives on, with the previous (valid) value
    steps(inst, 0.01, 5)
    assert math.isfinite(inst.get(["theta[1]"]).tolist()[0])
    inst.close()


def test_inconsistent_parameters_refused_at_initialization(fmu_path):
    inst = FmuInstance(fmu_path, logging=True)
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
        fmpy.simulate_fmu(
            str(fmu_path),
            stop_time=1.0,
            start_values={"loading": 2, "K": -1.0},
            logger=lambda *a: None,
        )
    with pytest.raises(FMICallException):
        fmpy.simulate_fmu(
            str(fmu_path), stop_time=1.0, start_values={"constraint": 3}, logger=lambda *a: None
        )


def test_bad_changes_mid_run_keep_the_instance(fmu_path):
    inst = FmuInstance(fmu_path, logging=True).initialize()
    steps(inst, 0.01, 10)
    with pytest.raises(FmuError, match="returned fmi2Error.*ce"):
        inst.set({"ce": -1.0})  # refused at once; the old value stays
    assert inst.get(["ce"]).tolist()[0] == 0.0 and "ce" in inst.text()
    with pytest.raises(FmuError, match="returned fmi2Error.*fixed"):
        inst.set({"m[1]": 2.0})  # fixed after initialization
    assert "fixed" in inst.text()
    with pytest.raises(FmuError, match="returned fmi2Discard.*step size"):
        inst.step(-0.01)  # non-positive step: discarded
    assert "step size" in inst.text()
    steps(inst, 0.01, 10)  # still alive
    assert math.isfinite(inst.get(["theta[1]"]).tolist()[0])
    inst.close()


def test_integrator_failure_discards_and_terminates(fmu_path):
    inst = FmuInstance(fmu_path, logging=True).initialize()
    steps(inst, 0.01, 10)
    inst.set({"F": 1e300})  # valid but absurd: the state overflows, the step size underflows
    with pytest.raises(FmuError, match="returned fmi2Discard") as failed:
        inst.step(0.01)
    assert "terminated" in str(failed.value) and failed.value.status == 2
    assert inst.fmu.getBooleanStatus(3)  # fmi2Terminated: a master stops here (no hang)
    assert inst.fmu.getRealStatus(2) == pytest.approx(0.1)  # fmi2LastSuccessfulTime
    inst.close()
    # fmpy.simulate_fmu stops at the failure (fmi2Terminated) and returns what it has: no hang, no
    # NaN (or initialization is refused with the reason)
    assert_huge_load_from_the_start_is_refused(fmu_path, "initial step size")


def test_singular_start_refused(fmu_path):
    inst = FmuInstance(fmu_path, logging=True)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set({"theta_start[2]": math.pi / 2})  # the skate across the guide: Xdot undefined
    with pytest.raises(FMICallException, match="status 3"):
        inst.fmu.exitInitializationMode()
    assert "cannot be solved for Xdot" in inst.text()
    inst.close()


def test_huge_start_refused_with_error_not_fatal(fmu_path):
    """A finite but absurd start value: fmi2Error at exitInitializationMode with a message, and the
    instance still answers getReal (NaN outputs, a warning) before and after, never fmi2Fatal."""
    inst = FmuInstance(fmu_path, logging=True)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set({"omega_start[1]": 1e300})
    before = inst.get(
        ["theta[1]", "omega[1]", "p"]
    ).tolist()  # the provisional stepper: refused, not Fatal
    assert all(math.isnan(v) for v in before)
    assert "outputs not available" in inst.text()
    with pytest.raises(FMICallException, match="status 3"):
        inst.fmu.exitInitializationMode()
    assert (
        "initialization refused" in inst.text()
        and "non-finite derivative at the start" in inst.text()
    )
    assert not any(status == 4 for status, _, _ in inst.messages)  # no fmi2Fatal logged
    after = inst.get(["theta[1]", "omega[1]", "p", "E_kin"]).tolist()
    assert all(math.isnan(v) for v in after)
    with pytest.raises(FMICallException, match="status 2"):
        inst.fmu.doStep(0.0, 0.01)
    inst.close()


def _structure(fmu):
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    names = [sv.get("name") for sv in root.find("ModelVariables").findall("ScalarVariable")]
    return root, names


def test_outputs_declare_no_direct_feedthrough(fmu_path, fmu_column_n3):
    """The column's inputs act through the next doStep only: every output declares dependencies=""
    (not FMI's default of every known, which shows a master a false algebraic loop)."""
    for fmu in (fmu_path, fmu_column_n3):
        root, names = _structure(fmu)
        unknowns = root.find("ModelStructure").find("Outputs").findall("Unknown")
        assert len(unknowns) == sum(
            v.causality == "output"
            for v in fmu_variables(len([n for n in names if n.startswith("theta[")]))
        )
        for u in unknowns:
            assert u.get("dependencies") == "", names[int(u.get("index")) - 1]
            assert u.get("dependenciesKind") is None
        md = read_model_description(str(fmu))
        assert all(o.dependencies == [] for o in md.outputs)


def _feedthrough(fmu, inputs, outputs, start_inputs, start=None):
    """{output: set of inputs} whose change at a communication point changes the output there."""
    inst = FmuInstance(fmu, logging=True).initialize(start)
    inst.set(start_inputs)
    steps(inst, 0.01, 20)
    inst.set(start_inputs)
    base = inst.get(outputs).tolist()
    seen = {o: set() for o in outputs}
    for name in inputs:
        old = start_inputs.get(name, 0.0)
        inst.set({name: old + 0.05})
        now = inst.get(outputs).tolist()
        for o, a, b in zip(outputs, base, now, strict=False):
            if a != b:
                seen[o].add(name)
        inst.set({name: old})
        assert inst.get(outputs).tolist() == base
    inst.close()
    return seen


def test_declared_dependencies_match_the_behaviour(fmu_path, fmu_driven):
    """Set each input at a communication point and read the outputs there, before any doStep: the
    column's outputs do not move (no feedthrough); the driven column's move as declared (all of
    them with beta0 = 0.3; at beta0 = 0 the skate's a_N = l_N sin(beta0) vanishes, and with it the
    dependence of Xdot on omega_in[N] and of torque[N] on F_in)."""
    from nhfmu.fmu.python.fmus import DRIVEN_OUTPUT_DEPENDENCIES
    from nhfmu.fmu.variables import DRIVEN_OUTPUTS

    driven_inputs = {
        "theta_in[1]": 0.1,
        "theta_in[2]": -0.05,
        "omega_in[1]": 0.2,
        "omega_in[2]": 0.1,
        "F_in": 0.5,
    }
    for fmu, start_inputs, start, exact in (
        (fmu_path, {"F_in": 0.3, "torque[1]": 0.2}, None, True),
        (fmu_driven, driven_inputs, None, False),
        (fmu_driven, driven_inputs, {"beta0": 0.3}, True),
    ):
        md = read_model_description(str(fmu))
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        declared = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
        assert set(declared) == set(outputs)
        # the Real ones (the column's stability flags, Integer 0/1, depend on no input)
        outputs = [v.name for v in md.modelVariables if v.name in declared and v.type == "Real"]
        seen = _feedthrough(fmu, inputs, outputs, start_inputs, start)
        for o in outputs:
            assert seen[o] <= declared[o], (fmu, o)  # no undeclared dependency
        if exact:
            assert seen == {o: declared[o] for o in outputs}, fmu
        assert all(declared[o] == set() for o in declared if o not in outputs)
    assert declared["X"] == declared["E_diss"] == declared["W_in"] == set() and declared[
        "p"
    ] == set(inputs)
    assert set(DRIVEN_OUTPUT_DEPENDENCIES) < {base for base, *_ in DRIVEN_OUTPUTS}


def test_declared_min_max_are_accepted_and_just_outside_refused(fmu_path):
    """FMI's min/max are inclusive: every declared bound is accepted by the parameter's own check
    (open bounds declared as the nearest float inside), the next float outward is refused; the
    text reads back as the same float (beta0's max no longer exceeds pi/2)."""
    from nhfmu.physics.parameters import ParameterError

    root, names = _structure(fmu_path)
    info = {v.name: v for v in fmu_variables(2)}
    checked = set()
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        v = info[sv.get("name")]
        typ = sv.find("Integer" if v.type == "Boolean" else v.type)  # FMI 2.0: a flag's 0/1
        for attr, outward in (("min", -math.inf), ("max", math.inf)):
            text = typ.get(attr)
            if text is None:
                continue
            bound = float(text) if v.type == "Real" else int(text)
            v.spec.check(bound, v.name)  # accepted
            if v.type == "Integer":
                beyond = bound + (1 if attr == "max" else -1)
            else:
                assert repr(bound) == text
                exact = float(v.spec.minimum if attr == "min" else v.spec.maximum)
                if v.spec.min_open if attr == "min" else v.spec.max_open:
                    # the nearest float inside (the smallest normal one next to 0); the bound
                    # itself is refused
                    inside = math.nextafter(exact, -outward)
                    assert bound == inside or (
                        exact == 0.0 and bound == math.copysign(sys.float_info.min, -outward)
                    )
                    beyond = exact
                else:
                    assert bound == exact
                    beyond = math.nextafter(bound, outward)
            with pytest.raises(ParameterError):
                v.spec.check(beyond, v.name)
            checked.add((v.base, attr))
    assert {
        ("l", "min"),
        ("k", "min"),
        ("beta0", "min"),
        ("beta0", "max"),
        ("m", "min"),
        ("rtol", "max"),
        ("constraint", "max"),
    } <= checked
    beta0 = next(sv for sv in root.find("ModelVariables") if sv.get("name") == "beta0").find("Real")
    assert float(beta0.get("max")) < math.pi / 2 and float(beta0.get("min")) > -math.pi / 2
    assert (
        float(
            next(sv for sv in root.find("ModelVariables") if sv.get("name") == "l[1]")
            .find("Real")
            .get("min")
        )
        > 0.0
    )


def test_state_carries_its_tolerances(fmu_path):
    """An FMU state restored into an instance of other tolerances continues with its own: serialize
    in an instance at rtol 1e-6, restore in one at rtol 1e-10, the same results bit for bit."""
    names = ("theta[1]", "theta[2]", "omega[1]", "X", "p", "E_diss")
    a = FmuInstance(fmu_path, "a", logging=True).initialize({"rtol": 1e-6})
    steps(a, 0.01, 150)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    t_saved = a.time
    first = steps(a, 0.05, 60, names)
    b = FmuInstance(fmu_path, "b", logging=True).initialize({"rtol": 1e-10})
    steps(b, 0.01, 10)
    reference = FmuInstance(fmu_path, "c", logging=True).initialize({"rtol": 1e-10})
    steps(reference, 0.01, 150)
    tight = steps(reference, 0.05, 60, names)
    state = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(state)
    b.time = t_saved
    assert steps(b, 0.05, 60, names) == first
    assert first != tight  # the tolerances do matter
    for inst in (a, b, reference):
        inst.close()


def test_fmu_carries_only_the_package_sources(fmu_path, tmp_path):
    """The FMU's copy of nhfmu: the tracked *.py files of its runtime part (errors, physics, the
    FMU variables, the steppers, the slave), no __pycache__, no strays, none of the analysis,
    linear or scenario layers, no build or hosting code."""
    import shutil

    from nhfmu.fmu.building.pythonfmu import PACKAGE_DIR, package_sources, runtime_sources

    with zipfile.ZipFile(fmu_path) as z:
        copied = sorted(
            n[len("resources/nhfmu/") :] for n in z.namelist() if n.startswith("resources/nhfmu/")
        )
    assert copied == sorted(p.as_posix() for p in runtime_sources())
    assert copied and all(n.endswith(".py") and "__pycache__" not in n for n in copied)
    assert "fmu/stepping/reference_stepper.py" in copied and "fmu/python/slave.py" in copied
    assert "physics/model.py" in copied
    assert not any(
        n.startswith(
            ("analysis/", "linear/", "scenarios/", "fmu/hosting/", "fmu/native/", "fmu/building/")
        )
        or n in ("cli.py", "fmu/python/fmus.py", "fmu/core/sources.py")
        for n in copied
    )
    git = shutil.which("git")
    if (
        git is not None
        and subprocess.run([git, "rev-parse"], cwd=PACKAGE_DIR, capture_output=True).returncode == 0
    ):
        tracked = subprocess.run(
            [git, "ls-files", "--", "."], cwd=PACKAGE_DIR, capture_output=True, text=True
        ).stdout.split()
        assert set(copied) <= set(tracked)
    # a package folder of its own: tracked files only in a checkout, every *.py outside one
    pkg = tmp_path / "pkg"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("")
    (pkg / "b.py").write_text("")
    (pkg / "notes.txt").write_text("")
    (pkg / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"")
    (pkg / "__pycache__" / "stray.py").write_text("")
    if (
        git is None
        or subprocess.run([git, "rev-parse"], cwd=pkg, capture_output=True).returncode != 0
    ):
        assert package_sources(pkg) == [Path("a.py"), Path("b.py")]  # not a checkout: every *.py
    if git is not None:
        subprocess.run([git, "init", "-q"], cwd=pkg, check=True)
        subprocess.run([git, "add", "a.py"], cwd=pkg, check=True)
        assert package_sources(pkg) == [Path("a.py")]  # b.py is not tracked
        # an installed copy in a virtual environment inside some other checkout: git tracks none
        # of its files, so it is not a checkout of the package
        tree = tmp_path / "tree"
        installed = tree / ".venv" / "site-packages" / "pkg"
        installed.mkdir(parents=True)
        (installed / "a.py").write_text("")
        (tree / ".gitignore").write_text(".venv/\n")
        subprocess.run([git, "init", "-q"], cwd=tree, check=True)
        subprocess.run([git, "add", ".gitignore"], cwd=tree, check=True)
        assert package_sources(installed) == [Path("a.py")]


# --- a non-Python host ---------------------------------------------------------------------------
def test_c_host_without_ld_preload_matches_fmpy(fmu_path, c_host, tmp_path):
    from .conftest import c_host_command

    unzip = tmp_path / "fmu"
    with zipfile.ZipFile(fmu_path) as z:
        z.extractall(unzip)
    names = ["theta[1]", "theta[2]", "omega[1]", "X", "p", "E_kin", "E_diss"]
    settings = {"omega_start[1]": 0.02, "F": 80.0}
    env = {
        "PATH": "/usr/bin:/bin",
        "HOME": str(tmp_path),
    }  # no LD_PRELOAD, no PYTHONPATH/PYTHONHOME
    run = subprocess.run(
        c_host_command(c_host, unzip, fmu_path, 20, 0.01, names, settings=settings),
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    c_rows = np.array([[float(x) for x in line.split(",")] for line in run.stdout.split()])
    res = fmpy.simulate_fmu(
        str(fmu_path), stop_time=20.0, output_interval=0.01, start_values=settings, output=names
    )
    assert c_rows.shape == (len(res), len(names) + 1)
    assert np.abs(c_rows[:, 0] - res["time"]).max() < 1e-9
    for j, n in enumerate(names, start=1):
        assert np.abs(c_rows[:, j] - res[n]).max() < 1e-9, n
    # the embedded interpreter imported the copy of nhfmu inside the FMU's resources
    assert f"nhfmu from {unzip}/resources" in run.stderr
