"""Fixtures of the FMU tests: the C test host (tests/fmu/c_host/fmu_host.c) compiled once per
session, and how to call it; the native FMUs several modules use, built once per session
(``shared``: however many xdist workers ask)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import fmpy
import pytest

from nhfmu.fmu.building.compiler import host_flags, sanitizing
from nhfmu.fmu.model_description import fmi_headers

from ..conftest import shared

C_HOST_SOURCE = Path(__file__).resolve().parent / "c_host" / "fmu_host.c"

#: a test of what a sanitizer build changes (the libraries it needs, valgrind, which cannot run
#: an ASan binary): skipped in the sanitizer step of CI (NHFMU_SANITIZE=1, docs/reliability.md)
NOT_UNDER_SANITIZERS = pytest.mark.skipif(
    sanitizing(), reason="NHFMU_SANITIZE: the binaries are sanitizer builds"
)


#: what CI's sanitizer step runs (marker "sanitize", .ci/run): whole modules, and of the others
#: the tests whose names contain one of the words. Every module that exercises the C: the C
#: programs of every FMU with ASan's leak check (FMI 2.0 and 3.0 column, controller), the random
#: call sequences (native FMI 2.0 and 3.0 CS and ME, controller, the pythonfmu FMU stepping the
#: compiled core), corrupted states and discards, the FMI 3.0 FMUs, the pythonfmu FMU's C layer
#: against a hostile host, the compiled core's stepping paths and its O(N) recursions, the
#: controller in a loop, refusals, derivatives, trajectories and resets of the native FMU. Left
#: out: what only builds, validates or inspects a binary, and the 200-bar builds (a minute under
#: ASan for a path the smaller chains take).
SANITIZED = {
    "test_fmu_states.py": None,
    "test_fmi_sequences.py": None,
    "test_discard.py": None,
    "test_fmi3.py": None,
    "test_fmi_robustness.py": None,
    "test_compiled_stepper.py": None,
    "test_large_n_core.py": ("recursion", "constraint_holds", "dual_derivatives", "energy_ledger"),
    "test_closed_loop.py": ("minus_K", "off_before", "refuses_a_non_finite", "decays_at"),
    # the eigenvalue solver, the continuation and the searches; the grid's 184 library cases
    # are left to the plain run (minutes under ASan)
    "test_stability_outputs.py": (
        "rotary",
        "moves_with_X",
        "lossless",
        "fold",
        "mid_run",
        "spring_loading",
        "fmi3_gives",
        "critical_loads_and_margin",
        "events",
        "core_api",
        "low_end_by_arnoldi",
        "jacobians_at_rest",
        "derivatives_along_X",
    ),
    "test_native_fmu.py": (
        "memory_checkers",
        "bad_input",
        "foreign_state",
        "non_finite",
        "never_hands_out",
        "refuses_what",
        "nan_seed",
        "state_round_trip",
        "continue_bit_identically",
        "instances_are_independent",
        "directional_derivatives_equal",
        "runaway_step_from_zero_is_discarded_within_seconds[k[1] = 1e30-native]",
        "c_physics",
        "dual_jacobian",
        "three_random_bars",
        "match_differences",
        "reset_returns",
        "tunable_and_input",
        "outputs_before",
        "failing_step_stops",
    ),
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        words = SANITIZED.get(item.path.name, ())
        if words is None or any(word in item.name for word in words):
            item.add_marker(pytest.mark.sanitize)


@pytest.fixture(scope="session")
def native_builds(tmp_path_factory):
    """The native FMUs several modules use, built once a session: 2 (the FMI 2.0 column, N = 2),
    3 (its FMI 3.0 twin) and "controller" (the LQR controller of the headline case)."""
    from nhfmu.fmu.native.builder import build_controller_fmu, build_native_fmu
    from nhfmu.linear.control import lqr_design

    def make(folder):
        return {
            2: build_native_fmu(2, folder),
            3: build_native_fmu(2, folder, fmi=3),
            "controller": build_controller_fmu(lqr_design(), folder),
        }

    return shared(tmp_path_factory, "native_builds", make)


def compile_c_host(source, target, optimization="-O2"):
    """A C host of the suite compiled from ``source`` (with the sanitizers under NHFMU_SANITIZE: a
    host that loads an ASan library must be one, and then its leaks are checked; and
    NHFMU_EXTRA_CFLAGS last, as the FMUs)."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    subprocess.run(
        [gcc, optimization, "-g", "-Wall", f"-I{fmi_headers()}", str(source), *host_flags()]
        + ["-o", str(target), "-ldl", "-lm"],
        check=True,
    )
    return target


@pytest.fixture(scope="session")
def c_host(tmp_path_factory):
    """The path of the compiled C host (skips without a C compiler or the FMI headers)."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None or not (fmi_headers() / "fmi2Functions.h").exists():
        pytest.skip("no C compiler or FMI headers")
    return shared(
        tmp_path_factory,
        "c_host",
        lambda folder: compile_c_host(C_HOST_SOURCE, folder / "fmu_host"),
    )


def c_host_command(host, folder, fmu, stop, step, outputs, options=(), settings=None):
    """The C host's command line for the unzipped FMU ``folder`` (of the .fmu ``fmu``): run to
    ``stop`` with communication step ``step`` and print the Real ``outputs``; ``settings``
    {name: value} are set before initialization."""
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return (
        [str(host), *options, str(folder), md.coSimulation.modelIdentifier, md.guid]
        + [str(stop), str(step), ",".join(str(vr[n]) for n in outputs)]
        + [f"{vr[k]}={v!r}" for k, v in (settings or {}).items()]
    )


@pytest.fixture(scope="session")
def loop_components(tmp_path_factory):
    """The closed loop's parts, built once per session: the LQR design of the headline case
    (1.5 F_cr, torque[1], Q = I, R = 1), the native column FMU (N = 2) and the controller FMU."""
    from nhfmu.fmu.native.builder import build_controller_fmu, build_native_fmu
    from nhfmu.linear.control import lqr_design

    design = lqr_design()  # each worker's own (it holds lambdas: no pickle), the same numbers

    def make(folder):
        return build_native_fmu(2, folder), build_controller_fmu(design, folder)

    return (design, *shared(tmp_path_factory, "loop_components", make))


def assert_huge_load_from_the_start_is_refused(fmu, refusal):
    """fmpy.simulate_fmu of ``fmu`` from F = 1e300 (valid but absurd: the state overflows) stops at
    a clear refusal and returns nothing non-finite: the first step discards (fmpy stops there with
    at most two rows, all finite) or, where the integrator's first step size underflows to 0
    (decided in the last bits of products near the overflow: C contracted into FMAs takes this
    way), exitInitializationMode is refused with a message containing ``refusal``."""
    import fmpy
    import numpy as np
    from fmpy.fmi1 import FMICallException

    messages = []
    try:
        res = fmpy.simulate_fmu(
            str(fmu),
            stop_time=5.0,
            output_interval=0.01,
            logger=lambda *a: messages.append(a[-1].decode()),
            start_values={"F": 1e300},
        )
    except FMICallException as exc:
        assert exc.function == "fmi2ExitInitializationMode", exc
        assert any(refusal in m for m in messages), messages
    else:
        assert len(res) <= 2 and all(np.all(np.isfinite(res[n])) for n in res.dtype.names)

