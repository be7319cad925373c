"""The column FMU's two stepping paths (issue 12, 26): the native core compiled into the FMU's
resources and driven through ctypes (``nhfmu.fmu.stepping.compiled_stepper``), and the reference
``nhfmu.physics`` through scipy's DOP853 (``nhfmu.fmu.stepping.reference_stepper``) of a build
without a C compiler.

Which path an FMU takes (the build, the log, a fallback), then the two paths against each other:
every output at every communication point within the error model's bound for two implementations
of one integrator at the default rtol 1e-8 (``tolerances.implementations``: 2e-7 of that output's
largest magnitude, growing with the periods of the limit cycle run; measured: up to 5e-8), the
constraint residual at rounding level on both, the same restart messages, refusals and failures
with the same statuses and messages; each path's FMU states continue bit for bit, and a state of
the other path is refused with fmi2Error.

The two paths share nothing but the equations: the C core's O(N) recursions against the
reference's bordered solve, the core's PI step-size control running freely across communication
points against scipy's plain control landing on each of them. Each is within its own global error
of the solution, so they agree to the integration tolerance, not to rounding.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import zipfile

import numpy as np
import pytest

from nhfmu.errors import FmuError, SimulationError
from nhfmu.fmu.building import compiler
from nhfmu.fmu.building.compiler import build_core_library
from nhfmu.fmu.hosting.host import FmuInstance
from nhfmu.fmu.python.fmus import build_fmu
from nhfmu.fmu.stepping.compiled_stepper import CompiledSimulation, load_core
from nhfmu.fmu.stepping.reference_stepper import ENGINE, ReferenceSimulation
from nhfmu.fmu.variables import START, stability_variables
from nhfmu.physics.parameters import default_parameters

from .. import tolerances

#: the FMUs' default rtol, at which the two paths step (see the module docstring)
RTOL = START["rtol"].default


def build_config(fmu) -> dict:
    with zipfile.ZipFile(fmu) as z:
        return json.loads(z.read("resources/nhfmu_build.json"))


def run(fmu, start=None, n=1000, h=0.01, schedule=None):
    """(output names, their values after each of n steps, the messages of the run): ``schedule``
    {step index: {name: value}} sets values before that step."""
    inst = FmuInstance(fmu, logging=True).initialize(start)
    # the column's outputs (the stability outputs: the compiled core's only, 0 on the reference)
    stability = {v.name for v in stability_variables()}
    names = [
        name
        for name, v in inst.variables.items()
        if v.causality == "output" and name not in stability
    ]
    rows = []
    try:
        for k in range(n):
            if schedule and k in schedule:
                inst.set(schedule[k])
            inst.step(h)
            rows.append(inst.get(names))
    finally:
        inst.close()
    return names, np.array(rows), inst.messages


def assert_paths_agree(compiled, reference, h=0.01):
    """The compiled core's run against the reference's (``run``'s results at steps of h): the
    constraint held to rounding, every other output within ``tolerances.implementations`` of the
    other path at the default rtol, relative to its largest magnitude over the run, its phase part
    growing with the periods of the motion (theta[1]'s) run; the same restarts."""
    names, a, log_a = compiled
    assert names == reference[0]
    b, log_b = reference[1], reference[2]
    assert a.shape == b.shape
    t = h * np.arange(1, len(b) + 1)
    residual = names.index("constraint_residual")
    # a(q) . qdot of 2N + 1 terms, each at most |omega| or |Xdot| times a bar's length (L = 1 m)
    rates = [j for j, n in enumerate(names) if n.startswith("omega[") or n == "Xdot"]
    bound = tolerances.rounding(b[:, rates], operations=len(rates) + 1)
    assert a[:, residual].max() <= bound and b[:, residual].max() <= bound
    others = [j for j in range(len(names)) if j != residual]
    cycle = tolerances.period(t, b[:, names.index("theta[1]")])
    for j in others:
        allowed = tolerances.implementations(b[:, j], RTOL, t, cycle)
        assert np.all(np.abs(a[:, j] - b[:, j]) <= allowed), names[j]
    restarts = lambda log: [m for _, _, m in log if "restarted" in m]  # noqa: E731
    assert restarts(log_a) == restarts(log_b)
    return restarts(log_a)


# --- which path ---------------------------------------------------------------------------------
def stepping_line(fmu) -> str:
    with FmuInstance(fmu, logging=True) as inst:
        inst.initialize()
        return next(m for _, _, m in inst.messages if m.startswith("initialized "))


def test_the_build_puts_the_compiled_core_into_the_fmu_and_the_fmu_steps_it(
    fmu_path, fmu_reference_stepper
):
    config = build_config(fmu_path)
    assert config["core_library"] == "libnhfmu_core_N2.so"
    with zipfile.ZipFile(fmu_path) as z:
        assert "resources/libnhfmu_core_N2.so" in z.namelist()
    assert stepping_line(fmu_path).endswith("stepping with the compiled core)")
    assert build_config(fmu_reference_stepper)["core_library"] is None
    with zipfile.ZipFile(fmu_reference_stepper) as z:
        assert not any("libnhfmu_core" in name for name in z.namelist())
    assert stepping_line(fmu_reference_stepper).endswith(f"stepping with {ENGINE})")


def test_without_a_compiler_the_fmu_steps_the_reference(
    fmu_reference_stepper, tmp_path, monkeypatch
):
    """No gcc or cc and no zig at build time: neither nhfmu's binary nor the core, pythonfmu's
    binary over the reference, the same results as the reference behind nhfmu's binary, bit for
    bit."""
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.setattr(compiler, "cross_compiler_available", lambda: False)
    fmu = build_fmu(2, tmp_path)
    monkeypatch.undo()
    config = build_config(fmu)
    assert config["core_library"] is None and config["status_layer"] is False
    names, values, log = run(fmu, n=300)
    assert np.array_equal(values, run(fmu_reference_stepper, n=300)[1])
    assert np.all(np.isfinite(values))


@pytest.mark.cross
def test_without_a_host_compiler_zig_compiles_the_core(fmu_path, tmp_path, monkeypatch):
    """No gcc or cc at build time but the cross extra: zig compiles the core for this machine and
    the FMU steps it (not the reference); zig's clang and gcc both build without contraction
    (-ffp-contract=off), so the outputs equal the gcc-built core's within rounding of the
    integration's own decisions: the error model's bound for two implementations."""
    pytest.importorskip("ziglang", reason='the cross extra: pip install "nhfmu[cross]"')
    real = shutil.which
    monkeypatch.setattr(shutil, "which", lambda name: None if name in ("gcc", "cc") else real(name))
    assert compiler.core_compiler() == "zig"
    fmu = build_fmu(2, tmp_path)
    monkeypatch.undo()
    assert build_config(fmu)["core_library"] == "libnhfmu_core_N2.so"
    assert stepping_line(fmu).endswith("stepping with the compiled core)")
    assert_paths_agree(run(fmu, n=300), run(fmu_path, n=300))


def test_a_core_that_cannot_be_loaded_falls_back_to_the_reference_with_a_warning(
    fmu_path, fmu_reference_stepper, tmp_path
):
    broken = tmp_path / "NonholonomicColumn_N2.fmu"
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "resources/libnhfmu_core_N2.so":
                data = b"not a shared library"
            dst.writestr(item, data)
    names, values, log = run(broken, n=300)
    warnings = [m for status, _, m in log if status == 1]
    assert len(warnings) == 1 and "the compiled core" in warnings[0]
    assert "cannot be loaded" in warnings[0] and f"stepping with {ENGINE}" in warnings[0]
    assert np.array_equal(values, run(fmu_reference_stepper, n=300)[1])


# --- the two paths against each other -----------------------------------------------------------
@pytest.mark.parametrize("constraint", [1, 2])
def test_headline_case_agrees_on_both_paths(fmu_path, fmu_reference_stepper, constraint):
    """0 -> 100 s at 0.1 s, every output, on the limit cycle (measured: 3e-8 of its range; the
    error model's bound at 100 s: 6e-6). Communication steps of 0.1 s, half the core's step on the
    cycle: the reference lands on each (so at 0.01 s it would take ten times the steps)."""
    start = {"constraint": constraint}
    compiled = run(fmu_path, start, n=1000, h=0.1)
    reference = run(fmu_reference_stepper, start, n=1000, h=0.1)
    assert_paths_agree(compiled, reference, h=0.1)
    assert np.abs(reference[1][-100:, 0]).max() > 0.1  # on the limit cycle, not at rest


@pytest.mark.parametrize("constraint", [1, 2])
def test_three_bars_spring_misaligned_inputs_and_tunables_agree(
    fmu_column_n3, fmu_reference_stepper_n3, constraint
):
    """N = 3, spring loading, beta0 = 0.2, rotary inertias on two bars, inputs switched on and
    off, tunables changed mid-run: the same values (measured: 5e-8 of their ranges) and the same
    restarts."""
    start = {
        "J[1]": 0.01,
        "J[3]": 0.05,
        "constraint": constraint,
        "loading": 2,
        "K": 40.0,
        "Delta": 0.05,
        "beta0": 0.2,
        "omega_start[1]": 0.05,
    }
    schedule = {
        100: {"torque[2]": 0.3, "F_in": 0.5},
        200: {"K": 45.0, "ce": 1.0, "crL": 0.2},
        300: {"torque[2]": 0.0},
    }
    restarts = assert_paths_agree(
        run(fmu_column_n3, start, n=400, h=0.05, schedule=schedule),
        run(fmu_reference_stepper_n3, start, n=400, h=0.05, schedule=schedule),
        h=0.05,
    )
    assert len(restarts) == 3 and "K = 40 -> 45" in restarts[1]


def refusals(fmu, start, steps=0, mid_run=None):
    """The statuses and messages (other than fmi2OK) of an initialization with ``start``, a few
    steps and a change ``mid_run``, and what failed."""
    failures = []
    with FmuInstance(fmu) as inst:
        for what, call in (
            ("initialize", lambda: inst.initialize(start)),
            ("step", lambda: [inst.step(0.01) for _ in range(steps)]),
            ("set", lambda: inst.set(mid_run or {})),
            ("step after", lambda: inst.step(0.01)),
        ):
            try:
                call()
            except FmuError as exc:
                failures.append((what, exc.status))
        return failures, [(s, m) for s, _, m in inst.messages if s != 0]


@pytest.mark.parametrize(
    "start, steps, mid_run",
    [
        ({"d[1]": 0.6}, 0, None),
        ({"loading": 2, "K": 0.0}, 0, None),
        ({"m[1]": 0.0, "m[2]": 0.0, "ML": 0.0, "IrL": 0.0}, 0, None),
        ({"theta_start[2]": math.pi / 2}, 0, None),
        ({"omega_start[1]": 1e300}, 0, None),
        (None, 2, {"F": 1e300}),
        (None, 2, {"ci": -1.0}),
        (None, 2, {"m[1]": 2.0}),
    ],
)
def test_refusals_and_failures_are_the_same_on_both_paths(
    fmu_path, fmu_reference_stepper, start, steps, mid_run
):
    """The same calls fail with the same statuses and messages, but for two things each path says
    in its own words: the size of a step that underflowed (each integrator's own step sequence)
    and why a constraint is singular (the reference: ``nhfmu.physics.model.check_constraint``)."""
    compiled = refusals(fmu_path, start, steps, mid_run)
    assert compiled[0] and compiled[1]  # something was refused, with a message
    assert own_words(compiled) == own_words(refusals(fmu_reference_stepper, start, steps, mid_run))


def own_words(result):
    """``refusals``' result with the step size of an underflow and the explanation of a singular
    constraint replaced by placeholders."""
    failures, messages = result
    underflow = re.compile(r"step size \S+( \S+)? s underflow")
    singular = re.compile(r"(cannot be solved for Xdot: a_X = \S+) \((theta_N [^()]*)\)")
    return failures, [
        (status, singular.sub(r"\1 (...)", underflow.sub("step size ... s underflow", message)))
        for status, message in messages
    ]


# --- FMU states -----------------------------------------------------------------------------------
def test_each_path_continues_its_own_states_bit_for_bit(fmu_reference_stepper):
    """(The compiled path's: tests/fmu/test_column_fmu.py, whose fmu_path steps the core.)"""
    names = ["theta[1]", "omega[2]", "p", "E_diss"]
    with FmuInstance(fmu_reference_stepper) as inst:
        inst.initialize({"F": 80.0})
        for _ in range(200):
            inst.step(0.01)
        saved = inst.get_state()
        blob = inst.fmu.serializeFMUstate(saved[0])
        first = [inst.step(0.013) or inst.get(names).tolist() for _ in range(100)]
        inst.set_state((inst.fmu.deSerializeFMUstate(blob), saved[1]))
        assert [inst.step(0.013) or inst.get(names).tolist() for _ in range(100)] == first


@pytest.mark.parametrize("direction", ["reference to compiled", "compiled to reference"])
def test_a_state_of_the_other_path_is_refused_and_changes_nothing(
    fmu_path, fmu_reference_stepper, direction
):
    source, target = (
        (fmu_reference_stepper, fmu_path)
        if direction == "reference to compiled"
        else (fmu_path, fmu_reference_stepper)
    )
    with FmuInstance(source) as a:
        a.initialize()
        for _ in range(100):
            a.step(0.01)
        blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    with FmuInstance(target) as b, FmuInstance(target) as fresh:
        for inst in (b, fresh):
            inst.initialize()
            for _ in range(50):
                inst.step(0.01)
        state = b.fmu.deSerializeFMUstate(blob)
        with pytest.raises(FmuError) as refused:
            b.set_state((state, 1.0))
        assert refused.value.status == 3  # fmi2Error
        saver, loader = (
            (ENGINE, "the compiled core")
            if direction == "reference to compiled"
            else ("the compiled core", ENGINE)
        )
        assert f"the FMU state was saved by {saver}; this instance steps with {loader}" in str(
            refused.value
        )
        for inst in (b, fresh):
            for _ in range(50):
                inst.step(0.01)
        assert b.get(["theta[1]", "X", "p"]).tolist() == fresh.get(["theta[1]", "X", "p"]).tolist()


# --- the steppers themselves --------------------------------------------------------------------
@pytest.fixture(scope="module")
def core_path(tmp_path_factory):
    return build_core_library(2, tmp_path_factory.mktemp("core"))


@pytest.fixture(scope="module")
def core_n2(core_path):
    return load_core(str(core_path), 2)


def test_compiled_simulation_agrees_with_the_reference_through_restarts(core_n2):
    """Both steppers through a tunable change and an input switched on at 10 s, to 20 s: the
    state within ``tolerances.implementations`` of each component's scale (measured: 3e-10), the
    same restarts; each path takes its own steps (the core runs freely, the reference lands on
    every communication point)."""
    params = default_parameters(2, constraint="violin", beta0=0.1, F=80.0)
    compiled, reference = CompiledSimulation(core_n2, params), ReferenceSimulation(params)
    for k in range(1, 201):
        if k == 100:
            for sim in (compiled, reference):
                sim.set_parameters({"F": 75.0})
                sim.set_inputs(0.2, [0.1, -0.1])
        compiled.advance(0.1 * k)
        reference.advance(0.1 * k)
    assert compiled.counters[2] == reference.counters[2] == 2
    assert reference.counters[0] >= 200 > compiled.counters[0] > 50
    a, b = np.array(compiled.state_vector()), np.array(reference.state_vector())
    for i in range(a.size):
        assert abs(a[i] - b[i]) <= tolerances.implementations(max(1.0, abs(b[i])), RTOL, 20.0)
    assert compiled.time == reference.time == 20.0


def test_compiled_simulation_runs_freely_across_communication_points(core_n2, reference_100):
    """The core's integrator does not restart at a communication point: 100 s at steps of 0.001,
    0.01 and 0.1 s end on the same state but for the sampling (the dense output's rounding), each
    within the integration bound of the tight reference."""
    for code, name in ((1, "skate"), (2, "violin")):
        ends = []
        for dt in (0.001, 0.01, 0.1):
            sim = CompiledSimulation(core_n2, default_parameters(2, constraint=name))
            for i in range(1, int(round(100 / dt)) + 1):
                sim.advance(i * dt)
            ends.append(np.array(sim.state_vector()[:5]))
        for end in ends:
            bound = tolerances.integration(np.abs(reference_100[code]).max(), RTOL, 100.0, 3.6)
            assert np.abs(end - reference_100[code]).max() <= bound
        assert np.abs(ends[0] - ends[2]).max() <= tolerances.rounding(np.abs(ends[2]), 100)


def test_compiled_simulation_refuses_another_n_and_another_steppers_state(core_n2):
    with pytest.raises(SimulationError, match="is for N = 2, not 3"):
        CompiledSimulation(core_n2, default_parameters(3))
    reference = ReferenceSimulation(default_parameters(2))
    compiled = CompiledSimulation(core_n2, default_parameters(2))
    with pytest.raises(SimulationError, match=re.escape(f"saved by {ENGINE}")):
        compiled.set_state(reference.get_state())
    with pytest.raises(SimulationError, match="saved by the compiled core"):
        reference.set_state(compiled.get_state())


def test_each_distinct_core_is_loaded_once_per_process(core_path, core_n2, tmp_path):
    copy = tmp_path / "copy.so"
    shutil.copy(core_path, copy)
    assert load_core(str(copy), 2) is core_n2
    copy.write_bytes(core_path.read_bytes() + b"\0")  # another file: loaded on its own
    assert load_core(str(copy), 2) is not core_n2
