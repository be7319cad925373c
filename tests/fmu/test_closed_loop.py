"""The closed loop as a system (issue 13): the LQR controller as a native FMU, the column and the
controller as an SSP archive and as one container FMU, run by fmpy's SSP master, fmpy's
simulate_fmu, a plain fmpy master loop and a C host."""

from __future__ import annotations

import json
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from nhfmu.analysis.equilibria import with_load
from nhfmu.analysis.stability import flutter_load
from nhfmu.cli import main
from nhfmu.errors import FmuError
from nhfmu.fmu.hosting.experiments import decay_rate
from nhfmu.fmu.hosting.host import FmuInstance, unzipped
from nhfmu.fmu.hosting.system import (
    build_container,
    build_ssp,
    master_loop,
    parameter_set,
    run_parameters,
    simulate_system,
)
from nhfmu.linear.control import design_report
from nhfmu.scenarios.lqr_flutter_suppression import limit_cycle

from .conftest import c_host_command

H = 0.01  # the communication step
T_ON = 1.5 * H  # after the first step, where fmpy's SSP master and the container differ
STOP = 60.0
STATES = ["theta[1]", "theta[2]", "omega[1]", "omega[2]"]


@pytest.fixture(scope="module")
def design(loop_components):
    return loop_components[0]  # the headline case at 1.5 F_cr, torque[1], Q = I, R = 1


@pytest.fixture(scope="module")
def fmus(tmp_path_factory, loop_components):
    design, column, controller = loop_components
    folder = tmp_path_factory.mktemp("closed_loop")
    return {
        "folder": folder,
        "column": column,
        "controller": controller,
        "ssp": build_ssp(column, controller, design.params, folder / "closed_loop.ssp", T_ON),
        "container": build_container(
            column, controller, design.params, folder / "closed_loop.fmu", H, T_ON
        ),
    }


@pytest.fixture(scope="module")
def runs(fmus, design):
    """The closed loop over [0, 60 s] by fmpy's SSP master, fmpy's simulate_fmu on the container
    and a plain fmpy master loop, each as {signal: values at t = h, 2h, ..., 60 s}."""
    n = int(round(STOP / H))
    ssp = simulate_system(fmus["ssp"], STOP, H)  # row k: the values after the step from k h
    container = fmpy.simulate_fmu(
        str(fmus["container"]), stop_time=STOP, step_size=H, output_interval=H
    )  # row k: the values at k h
    loop = master_loop(
        fmus["column"], fmus["controller"], run_parameters(design.params, T_ON), STOP, H
    )
    return {
        "ssp": {x: ssp[f"column.{x}"][:n] for x in STATES},
        "container": {x: container[f"column.{x}"][1 : n + 1] for x in STATES},
        "loop": {x: loop[x][:n] for x in STATES},
        "time": (np.arange(n) + 1) * H,
        "torque": {
            "ssp": ssp["controller.torque[1]"][:n],
            "container": container["controller.torque[1]"][:n],
            "loop": loop["torque[1]"][:n],
        },
    }


# --- the controller FMU -------------------------------------------------------------------------
def test_controller_fmu_validates_and_needs_libc_and_libm_only(fmus, design):
    assert validate_fmu(str(fmus["controller"])) == []
    binary = next((Path(unzipped(fmus["controller"])) / "binaries" / "linux64").glob("*.so"))
    libraries = subprocess.run(["ldd", str(binary)], capture_output=True, text=True).stdout
    names = {line.split()[0] for line in libraries.strip().splitlines()}
    assert {n.split(".so")[0] for n in names} <= {
        "linux-vdso",
        "libm",
        "libc",
        "/lib64/ld-linux-x86-64",
    }
    with zipfile.ZipFile(fmus["controller"]) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        assert "pythonfmu" not in " ".join(z.namelist()) and not any(
            n.endswith(".py") for n in z.namelist()
        )
    assert root.find("ModelExchange") is None and root.find("CoSimulation") is not None
    variables = root.find("ModelVariables").findall("ScalarVariable")
    by = {
        c: [v.get("name") for v in variables if v.get("causality") == c]
        for c in ("input", "output")
    }
    assert by == {"input": STATES, "output": ["torque[1]", "closed_loop_growth_rate"]}
    real = {v.get("name"): v.find("Real") for v in variables}
    gains = [float(real[f"K[1,{i}]"].get("start")) for i in range(1, 5)]
    assert gains == design.K.ravel().tolist()
    assert [real[f"K[1,{i}]"].get("unit") for i in range(1, 5)] == ["N.m/rad"] * 2 + [
        "N.m.s/rad"
    ] * 2
    assert [real[n].get("unit") for n in ("theta_eq[1]", "omega_eq[2]", "t_on")] == [
        "rad",
        "rad/s",
        "s",
    ]
    unknown, constant = root.find("ModelStructure/Outputs")
    index = {v.get("name"): str(i) for i, v in enumerate(variables, start=1)}
    assert constant.get("index") == index["closed_loop_growth_rate"]
    assert unknown.get("index") == index["torque[1]"]
    assert unknown.get("dependencies").split() == [index[x] for x in STATES]  # feedthrough


def test_controller_outputs_minus_K_times_the_deviation(fmus, design):
    rng = np.random.default_rng(13)
    eq = rng.normal(size=4) * 0.1
    with FmuInstance(fmus["controller"], name="controller") as ctl:
        start = {
            f"{x.split('[')[0]}_eq[{x.split('[')[1]}": v for x, v in zip(STATES, eq, strict=True)
        }
        ctl.initialize(start)
        for _ in range(3):
            x = rng.normal(size=4)
            ctl.set(
                dict(zip(STATES, x, strict=True))
            )  # read at once: the output follows (feedthrough)
            assert ctl.get(["torque[1]"])[0] == pytest.approx(-design.K[0] @ (x - eq), abs=1e-13)
            ctl.step(H)
        # exact directional derivatives: d torque / d x = -K
        vr = [ctl.vr[x] for x in STATES]
        for i in range(4):
            seed = [0.0] * 4
            seed[i] = 1.0
            (d,) = ctl.fmu.getDirectionalDerivative([ctl.vr["torque[1]"]], vr, seed)
            assert d == -design.K[0, i]
        # a tunable gain acts from the next step; a bad value is refused naming it
        ctl.set({"K[1,1]": 0.0})
        assert ctl.get(["torque[1]"])[0] == pytest.approx(-design.K[0] @ (x - eq), abs=1e-13)
        ctl.step(H)
        assert ctl.get(["torque[1]"])[0] == pytest.approx(
            -design.K[0, 1:] @ (x - eq)[1:], abs=1e-13
        )
        with pytest.raises(
            FmuError, match=r"parameter K\[1,1\] = nan is invalid: allowed a finite"
        ):
            ctl.set({"K[1,1]": float("nan")})
        with pytest.raises(FmuError, match=r"input theta\[2\] = inf refused: allowed a finite"):
            ctl.set({"theta[2]": float("inf")})


def test_controller_is_off_before_t_on(fmus):
    with FmuInstance(fmus["controller"]) as ctl:
        ctl.initialize({"t_on": 0.025, "theta[1]": 0.1})
        outputs = []
        for _ in range(4):
            outputs.append(ctl.get(["torque[1]"])[0])
            ctl.step(H)
        assert outputs[:3] == [0.0, 0.0, 0.0] and outputs[3] != 0.0  # acts from t = 0.03 >= t_on


def test_controller_refuses_a_non_finite_time_and_never_gives_a_stale_output(fmus):
    """doStep at a NaN communication point is fmi2Error with a message and the controller goes
    on (it returned fmi2OK, fmi2LastSuccessfulTime becoming NaN); an output that overflows
    (K[1,1] = 1e308) is fmi2Discard naming it (it was fmi2Warning with the last finite value)."""
    with FmuInstance(fmus["controller"]) as ctl:
        ctl.initialize({"theta[1]": 0.1})
        ctl.step(H)
        with pytest.raises(
            FmuError,
            match=r"fmi2DoStep: currentCommunicationPoint = nan is invalid: allowed a finite",
        ):
            ctl._call("fmi2DoStep", lambda: ctl.fmu.doStep(float("nan"), H))
        assert ctl.fmu.getRealStatus(2) == H  # fmi2LastSuccessfulTime
        ctl.step(H)  # goes on at t = H
        assert ctl.fmu.getRealStatus(2) == 2 * H
        ctl.set({"K[1,1]": 1e308})
        ctl.step(H)
        ctl.set({"theta[1]": 20.0})
        with pytest.raises(FmuError, match=r"torque\[1\] = -K \(x - x_eq\) is not finite"):
            ctl.get(["torque[1]"])


# --- the closed loop ----------------------------------------------------------------------------
def test_three_masters_run_the_same_loop(runs):
    """fmpy's SSP master, the container under fmpy.simulate_fmu and a plain fmpy master loop: the
    column's states agree to 1e-9 at every communication point, and so does the torque."""
    for x in STATES:
        scale = np.abs(runs["loop"][x]).max()
        assert np.abs(runs["ssp"][x] - runs["loop"][x]).max() <= 1e-9 * scale
        assert np.abs(runs["container"][x] - runs["loop"][x]).max() <= 1e-9 * scale
    torque = runs["torque"]
    # the container reports the controller's output at t_k from the inputs of t_k; the SSP row
    # of t_k holds it too (after the step, from the same inputs): both drive the next step
    assert np.abs(torque["ssp"] - torque["loop"]).max() <= 1e-9
    assert np.abs(torque["container"][2:] - torque["loop"][2:]).max() <= 1e-9


def test_closed_loop_decays_at_the_slowest_closed_loop_pole(runs, design):
    norm = np.sqrt(sum(runs["ssp"][x] ** 2 for x in STATES))
    rate = decay_rate(runs["time"], norm, 30.0, STOP)
    sampled = design.sampled_poles(H, delay_steps=1).real.max()  # the loop as the masters run it
    assert rate == pytest.approx(sampled, rel=1e-3)
    assert rate == pytest.approx(design.closed_poles.real.max(), rel=1e-3)
    assert norm[-1] < 1e-5 * norm[0]
    assert np.abs(runs["torque"]["ssp"]).max() == pytest.approx(2.2674, abs=1e-3)


def test_zero_gain_reaches_the_open_loop_limit_cycle(fmus):
    """With K = 0 the same SSP is the open loop: the limit cycle of the column alone (period
    11.681 s, |theta_1| up to 1.68 rad)."""
    zero = {f"controller.K[1,{i}]": 0.0 for i in range(1, 5)}
    result = simulate_system(fmus["ssp"], 150.0, H, zero)
    x = np.column_stack([result[f"column.{s}"] for s in STATES])
    assert np.all(result["controller.torque[1]"] == 0.0)
    cycle = limit_cycle(result["time"], x, t_from=75.0)
    assert cycle["period"] == pytest.approx(11.681, abs=2e-3)
    assert cycle["max_abs_state_on_cycle"][0] == pytest.approx(1.68, abs=0.01)


def test_the_design_step_reports_a_load_it_cannot_stabilise(design, capsys, tmp_path):
    run = with_load(design.params, 3.0 * flutter_load(design.params))
    text, stable = design_report(design, run)
    assert not stable and "does NOT stabilise" in text
    assert np.max(design.poles_at(run).real) == pytest.approx(1.13723, abs=1e-5)
    assert design_report(design)[1] and design_report(design, with_load(run, 76.0))[1]
    assert main(["controller", "--run-load-factor", "3", "--out", str(tmp_path)]) == 1
    out, err = capsys.readouterr()
    assert "run at F = 229.014 N (3 x the flutter load): closed-loop poles 1.13723, 0.813157" in out
    assert "does NOT stabilise" in out and "unstable" in err
    assert (tmp_path / "LqrController_N2.fmu").exists()


# --- the archives -------------------------------------------------------------------------------
def test_ssp_holds_the_fmus_connections_and_parameter_set(fmus, design):
    """Each component binds its own SSV file (bare names, one set named closed_loop), the place
    libcosim and ecos read; the system binds none (no value applied twice); fmpy's reader gives
    them back under hierarchical names."""
    with zipfile.ZipFile(fmus["ssp"]) as z:
        names = set(z.namelist())
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
        ssv = {e: ET.fromstring(z.read(f"resources/{e}.ssv")) for e in ("column", "controller")}
    assert {"resources/NonholonomicColumnNative_N2.fmu", "resources/LqrController_N2.fmu"} <= names
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    wires = {
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in ssd.iterfind(".//ssd:Connection", ns)
    }
    assert wires == {("controller", "torque[1]", "column", "torque[1]")} | {
        ("column", x, "controller", x) for x in STATES
    }
    assert ssd.find("ssd:System/ssd:ParameterBindings", ns) is None
    for component in ssd.iterfind("ssd:System/ssd:Elements/ssd:Component", ns):
        (binding,) = component.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", ns)
        assert binding.get("source") == f"resources/{component.get('name')}.ssv"
        assert binding.get("prefix") is None
    assert {root.get("name") for root in ssv.values()} == {"closed_loop"}
    values = {
        (e, p.get("name")): p[0].get("value")
        for e, root in ssv.items()
        for p in root.iter()
        if p.get("name") and len(p)
    }
    assert float(values["column", "F"]) == design.params.F
    assert float(values["column", "ci"]) == 1.5 and float(values["column", "rtol"]) == 1e-10
    assert values["column", "constraint"] == "1" and float(values["controller", "t_on"]) == T_ON
    bound = {p.name: p.value for p in parameter_set(fmus["ssp"]).parameters}
    expected = run_parameters(design.params, T_ON)
    assert {k: float(v) for k, v in bound.items()} == {k: float(v) for k, v in expected.items()}


def test_container_is_mended_validates_and_runs_in_a_c_host(fmus, c_host, runs):
    with zipfile.ZipFile(fmus["container"]) as z:
        config = json.loads(z.read("resources/container.json"))
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert {c["variableType"] for c in config["connections"]} == {"Float64"}
    outputs = [u.get("index") for u in root.find("ModelStructure/Outputs")]
    assert (
        len(outputs) == 5
        and [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")] == outputs
    )
    assert validate_fmu(str(fmus["container"])) == []
    folder = unzipped(fmus["container"])
    command = c_host_command(
        c_host, folder, fmus["container"], 2.0, H, [f"column.{x}" for x in STATES]
    )
    csv = subprocess.run(command, capture_output=True, text=True, check=True, env={}).stdout
    rows = np.array([[float(v) for v in line.split(",")] for line in csv.strip().splitlines()])
    for j, x in enumerate(STATES, start=1):
        assert np.abs(rows[1:, j] - runs["container"][x][:200]).max() <= 1e-12


def test_container_declares_what_its_runtime_does(fmus, runs, capfd):
    """The container declares no variable communication step size, no FMU state, no directional
    derivatives, and so it behaves: two instances in one process, one stepping h, one 2h (a
    constant whole multiple of its fixed step: doStep takes that many fixed steps), agree
    exactly at the common points and with fmpy.simulate_fmu; a step of 1.5 h is fmi2Error, as
    are the FMU state and the derivatives."""
    with zipfile.ZipFile(fmus["container"]) as z:
        cs = ET.fromstring(z.read("modelDescription.xml")).find("CoSimulation")
    claims = ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate")
    claims += ("canSerializeFMUstate", "providesDirectionalDerivative")
    assert [cs.get(k) for k in claims] == ["false"] * 4  # said, not left to FMI's defaults
    names = [f"column.{x}" for x in STATES]
    with FmuInstance(fmus["container"], "fine") as fine, FmuInstance(fmus["container"]) as coarse:
        fine.initialize()
        coarse.initialize()
        for k in range(100):
            fine.step(H)
            if k % 2:
                coarse.step(2 * H)
                assert np.array_equal(coarse.get(names), fine.get(names))
        assert np.array_equal(fine.get(names), [runs["container"][x][99] for x in STATES])
        capfd.readouterr()
        with pytest.raises(
            FmuError, match=r"fmi2DoStep\(t = 1 s, h = 0.015 s\) returned fmi2Error"
        ):
            coarse.step(1.5 * H)
        with pytest.raises(FmuError, match="fmi2GetFMUstate returned fmi2Error"):
            coarse.get_state()
        vr = [coarse.vr[names[0]]]
        with pytest.raises(FmuError, match="fmi2GetDirectionalDerivative returned fmi2Error"):
            coarse._call(
                "fmi2GetDirectionalDerivative",
                lambda: coarse.fmu.getDirectionalDerivative(vr, vr, [1.0]),
            )
    # the container logs to standard output, not through the host's logger
    logged = capfd.readouterr().out
    assert "communicationStepSize=0.015 must be an even multiple of fixedStepSize=0.01" in logged
    assert logged.count("Function is not implemented") == 2


def test_pythonfmu_column_in_the_ssp(tmp_path, fmus, design):
    """`nhfmu system --pythonfmu`: the same loop with the pythonfmu column, to the integrators'
    agreement."""
    ssp = tmp_path / "python.ssp"
    assert main(["system", "--pythonfmu", "--t-on", str(T_ON), "--out", str(ssp)]) == 0
    with zipfile.ZipFile(ssp) as z:
        assert "resources/NonholonomicColumn_N2.fmu" in z.namelist()
    python = simulate_system(ssp, 5.0, H)
    native = simulate_system(fmus["ssp"], 5.0, H)
    for x in STATES:
        assert np.abs(python[f"column.{x}"] - native[f"column.{x}"]).max() <= 1e-9


@pytest.mark.parametrize(
    "argv, words",
    [
        (["controller", "--input", "torque[3]"], "input 'torque[3]' is not an input"),
        (["controller", "--input", "F_in"], "no stabilizing LQR gain through F_in"),
        (["controller", "--q-diag", "1", "1"], "Q is invalid"),
        (["controller", "--r", "-1"], "--r = [-1.0] is invalid"),
        (["controller", "--alpha", "-1"], "alpha = -1.0 is invalid"),
        (["controller", "--load-factor", "0"], "--load-factor = 0.0 is invalid"),
        (["system", "--step", "0"], "--step = 0.0 is invalid"),
    ],
)
def test_bad_options_exit_2_with_one_line(argv, words, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_controller_gives_the_closed_loop_growth_rate_at_its_design_point(fmus, design):
    """closed_loop_growth_rate, a constant output: the largest real part of the eigenvalues of
    A - B K (the column's linearization at the design load under the design's gain, computed
    here from the open loop's state space) as the FMU reads it, before and after initialization
    and with K tuned (it is the design's); declared with no dependency and no initial unknown."""
    A = np.asarray(design.sys.A, float)
    B = design._input_matrix(design.sys)
    poles = np.linalg.eigvals(A - B @ design.K)
    expected = poles.real.max()
    # eigenvalues of a nonnormal matrix to its norm times the rounding (Bauer-Fike, well-separated)
    tolerance = 1e-10 * np.linalg.norm(A - B @ design.K, 2)
    md = read_model_description(str(fmus["controller"]))
    v = next(v for v in md.modelVariables if v.name == "closed_loop_growth_rate")
    assert (v.causality, v.variability, v.unit) == ("output", "constant", "1/s")
    assert abs(float(v.start) - expected) <= tolerance and expected < 0
    output = next(o for o in md.outputs if o.variable.name == v.name)
    assert output.dependencies == []
    assert v.name not in {u.variable.name for u in md.initialUnknowns}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped(fmus["controller"]),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="controller",
    )
    fmu.instantiate()
    read = [fmu.getReal([v.valueReference])[0]]
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    gain = next(g for g in md.modelVariables if g.name == "K[1,1]")
    fmu.setReal([gain.valueReference], [2.0 * float(gain.start)])
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    read.append(fmu.getReal([v.valueReference])[0])
    fmu.terminate()
    fmu.freeInstance()
    assert read == [float(v.start)] * 2
