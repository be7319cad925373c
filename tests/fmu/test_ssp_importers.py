"""The SSP of the closed loop in three SSP importers: fmpy's reader and SSP master
(``nhfmu.fmu.hosting.system.simulate_system``), libcosim (libcosimpy) and ecos (ecospy). Each runs
the archive as written, applies its parameter set (the bindings on the components: the run case at
1.5 F_cr, the column's rtol 1e-10, the controller's t_on) and gives the column's outputs of fmpy's
run to 1e-9 over 60 s."""

from __future__ import annotations

import ctypes
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from nhfmu.fmu.hosting.host import model_description
from nhfmu.fmu.hosting.system import PARAMETER_SET, build_ssp, run_parameters, simulate_system

H = 0.01  # the communication step
T_ON = 1.5 * H  # the controller acts from the second step: how the loop starts is then the same
STOP = 60.0
N_STEPS = int(round(STOP / H))

# ecospy's binary needs libtbb.so.12: the system's, or the tbb wheel's in this environment
_TBB = Path(sys.prefix, "lib", "libtbb.so.12")
if _TBB.exists():
    ctypes.CDLL(str(_TBB), mode=ctypes.RTLD_GLOBAL)

from ecospy import EcosSimulation  # noqa: E402
from ecospy.lib import EcosLib  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402


@pytest.fixture(scope="module")
def case(loop_components, tmp_path_factory):
    design, column, controller = loop_components
    ssp = build_ssp(
        column, controller, design.params, tmp_path_factory.mktemp("ssp") / "loop.ssp", T_ON
    )
    # the Real outputs (each master reads them as Real; the column's stability flags are not)
    outputs = {
        element: [
            v.name
            for v in model_description(fmu).modelVariables
            if v.causality == "output" and v.type == "Real"
        ]
        for element, fmu in (("column", column), ("controller", controller))
    }
    return {"ssp": ssp, "outputs": outputs, "parameters": run_parameters(design.params, T_ON)}


def run_fmpy(ssp, outputs) -> dict[tuple[str, str], np.ndarray]:
    """fmpy's SSP master: row k holds the values after the step from t_k, at t_k + h."""
    result = simulate_system(ssp, STOP, H)
    return {(e, x): result[f"{e}.{x}"][:N_STEPS] for e, names in outputs.items() for x in names}


def run_libcosim(ssp, outputs, parameters):
    """libcosim's fixed-step master, the values after each step from a last-value observer; and
    the parameters as the FMUs hold them after the run's initialization."""
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(H * 1e9)))  # ns
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    refs = {
        e: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
        for e, i in index.items()
    }

    rows = {(e, x): np.empty(N_STEPS) for e, names in outputs.items() for x in names}
    for k in range(N_STEPS):
        execution.step()
        for e, names in outputs.items():
            got = observer.last_real_values(index[e], [refs[e][x] for x in names])
            for x, value in zip(names, got, strict=True):
                rows[e, x][k] = value
    applied = {}
    for name, value in parameters.items():
        e, x = name.split(".", 1)
        read = observer.last_integer_values if isinstance(value, int) else observer.last_real_values
        applied[name] = read(index[e], [refs[e][x]])[0]
    return rows, applied, execution.status().current_time * 1e-9


def run_ecos(ssp, outputs, parameters, parameter_set=PARAMETER_SET):
    """ecos's fixed-step master with the SSP's parameter set named at ``init`` (ecos applies a
    set only when named), the values after each step."""
    EcosLib.set_log_level("warn")
    simulation = EcosSimulation(step_size=H, ssp_path=str(ssp))
    try:
        simulation.init(parameter_set=parameter_set)
        applied = {
            name: (simulation.get_integer if isinstance(value, int) else simulation.get_real)(
                name.replace(".", "::", 1)
            )
            for name, value in parameters.items()
        }
        rows = {(e, x): np.empty(N_STEPS) for e, names in outputs.items() for x in names}
        for k in range(N_STEPS):
            simulation.step()
            for (e, x), row in rows.items():
                row[k] = simulation.get_real(f"{e}::{x}")
        return rows, applied, simulation.get_time()
    finally:
        simulation.terminate()
        simulation.free()


@pytest.fixture(scope="module")
def fmpy_run(case):
    return run_fmpy(case["ssp"], case["outputs"])


def _column_outputs_match(rows, reference, outputs):
    for x in outputs["column"]:
        difference = np.abs(rows["column", x] - reference["column", x]).max()
        assert difference <= 1e-9, (x, difference)
    # the loop closed: the run is the controlled one (|theta_1| decays), not the open loop's cycle
    theta = np.abs(reference["column", "theta[1]"])
    assert theta[-500:].max() < 1e-5 * theta.max()


def test_libcosim_applies_the_parameter_set_and_runs_fmpys_loop(case, fmpy_run):
    """libcosim reads the bindings on the components and applies the first set of each as its
    default: every bound value is the FMUs' after initialization. Its master is a Jacobi scheme
    as fmpy's (all step, then the connections pass the values after the step; a direct
    feedthrough output is read right after the step, from the inputs of the step's start), so
    the controller's torque matches row for row too."""
    rows, applied, end = run_libcosim(case["ssp"], case["outputs"], case["parameters"])
    assert end == pytest.approx(STOP, abs=1e-12)
    assert applied == case["parameters"]
    _column_outputs_match(rows, fmpy_run, case["outputs"])
    torque = ("controller", "torque[1]")
    assert np.abs(rows[torque] - fmpy_run[torque]).max() <= 1e-9


def test_ecos_applies_the_parameter_set_and_runs_fmpys_loop(case, fmpy_run):
    """ecos collects the bindings on the components into sets by name and applies the one named
    at ``init``. Its master steps as fmpy's, but after passing the connections it sets the inputs
    and reads the outputs again: the controller's output (direct feedthrough) then already
    follows the state after the step, x(t_k+1), which fmpy's row shows one step later (and which
    reaches the column in neither master before the next step). Aligned so, the torques agree
    from the second step on (before t_on both are 0)."""
    rows, applied, end = run_ecos(case["ssp"], case["outputs"], case["parameters"])
    assert end == pytest.approx(STOP, abs=1e-9)
    assert applied == case["parameters"]
    _column_outputs_match(rows, fmpy_run, case["outputs"])
    torque = ("controller", "torque[1]")
    assert rows[torque][0] == 0.0  # t = h < t_on
    assert np.abs(rows[torque][1:-1] - fmpy_run[torque][2:]).max() <= 1e-9
    assert np.abs(rows[torque][1:-1] - fmpy_run[torque][1:-1]).max() > 1e-3  # not the same row


def test_ecos_without_the_set_named_runs_the_fmus_defaults(case):
    """ecos applies no set unless named at ``init``: then the loop runs on the FMUs' defaults
    (F = 83.97 N, the FMU's rtol 1e-8, the feedback from t = 0) without a word, as libcosim and
    ecos both did while the set was bound on the system only."""
    EcosLib.set_log_level("warn")
    simulation = EcosSimulation(step_size=H, ssp_path=str(case["ssp"]))
    try:
        simulation.init()
        assert simulation.get_real("column::F") == pytest.approx(83.971767)
        assert simulation.get_real("column::rtol") == 1e-8
        assert simulation.get_real("controller::t_on") == 0.0
    finally:
        simulation.terminate()
        simulation.free()


def test_the_closed_loop_page_runs(tmp_path, monkeypatch, capsys):
    """docs/closed-loop.md's Python blocks, in order in one namespace and an empty folder: they
    build the three artefacts and run the SSP in fmpy, libcosim and ecos and the container in
    fmpy; every run prints theta[1] at 10 s, the same to 1e-9, and the engines the run's load."""
    page = Path(__file__).resolve().parents[2] / "docs" / "closed-loop.md"
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)
    assert len(blocks) == 6
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(page), "exec"), namespace)
    lines = [[float(v) for v in line.split()] for line in capsys.readouterr().out.splitlines()]
    (time, theta_fmpy, _), (F_cosim, theta_cosim), (F_ecos, theta_ecos), (theta_container,) = lines
    F = namespace["design"].params.F
    assert time == pytest.approx(10.0) and F_cosim == F_ecos == F
    for theta in (theta_cosim, theta_ecos, theta_container):
        assert abs(theta - theta_fmpy) <= 1e-9
    assert abs(theta_fmpy) > 1e-4  # still moving at 10 s: a comparison that can fail
