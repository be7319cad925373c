"""The co-simulation scenarios (cosim/*.py) through the built FMUs with fmpy, their full runs
(tests/scenarios/conftest.py): each asserts the figures of merit its run measures, to the digits
docs/cosimulation.md prints where it prints them, and every scenario's energy ledger closes."""

from pathlib import Path

import numpy as np
import pytest

from nhfmu.scenarios import fmus, progress
from nhfmu.scenarios.measurements import ledger


@pytest.fixture
def out(tmp_path):
    return tmp_path / "output"


def _figures_exist(summary):
    assert summary["figures"]
    for f in summary["figures"]:
        assert Path(f).stat().st_size > 10_000


def test_driven_fmu_validates_with_units(fmu_dir):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    path = fmu_dir / "NonholonomicDriven_N2.fmu"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.coSimulation.modelIdentifier == "NonholonomicDriven_N2"
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["theta_in[1]"] == "rad" and units["omega_in[2]"] == "rad/s" and units["X"] == "m"
    assert units["p"] == "N" and units["torque[1]"] == "N.m" and units["F"] == "N"
    causality = {v.name: v.causality for v in md.modelVariables}
    assert {n for n, c in causality.items() if c == "input"} == {
        "F_in",
        "theta_in[1]",
        "theta_in[2]",
        "omega_in[1]",
        "omega_in[2]",
    }


def test_scenario1_limit_cycles(full_runs):
    s = full_runs["limit_cycles"]
    for c in ("skate", "violin"):
        r = s[c]
        assert r["return_residual"] < 1e-5  # the orbit returns onto itself (Poincare section)
        assert r["mean_velocity_spread"] < 2e-5  # constant mean velocity of the block
        assert r["mean_velocity"] > 1e-3
        assert r["ledger_closure"] < 1e-8
        assert r["tip_speed_ratio"] < 0.005  # the tip stops at the sharp corners of its trajectory
        assert abs(r["F"] / r["F_cr"] - 1.1) < 1e-12 and abs(r["F_cr"] - 76.33797) < 1e-4
    assert s["same_critical_load"] < 1e-9  # identical linearized stability...
    assert s["cycle_difference"] > 0.5  # ...different cycles
    assert s["skate"]["period"] == pytest.approx(6.2503, abs=5e-5)  # as docs/cosimulation.md
    assert s["violin"]["period"] == pytest.approx(6.4110, abs=5e-5)
    assert s["skate"]["mean_velocity"] == pytest.approx(0.009724, abs=5e-7)
    assert s["violin"]["mean_velocity"] == pytest.approx(0.005719, abs=5e-7)
    assert s["skate"]["amplitudes"][1] == pytest.approx(0.18, abs=5e-3)
    assert s["violin"]["amplitudes"][1] == pytest.approx(0.97, abs=5e-3)
    _figures_exist(s)


def test_scenario2_spring_loading_decays(full_runs):
    s = full_runs["spring_decay"]
    assert s["initial_spring_force"] > 2 * s["flutter_load"]  # compressed beyond flutter
    assert s["growth"] > 5e6  # the oscillation grows from 1e-7 ...
    assert s["final_spring_force"] < 0.05 * s["flutter_load"]  # ... relieves the spring for good
    assert s["time_spring_below_flutter"] == pytest.approx(18.2, abs=0.05)
    assert s["spring_above_after_peak"] < 1.01
    assert s["decay"] < 1e-4  # ... and decays
    assert s["flutter_load"] == pytest.approx(3.676, abs=5e-4)
    assert s["final_spring_force"] == pytest.approx(0.145, abs=5e-4)
    assert s["ledger_closure"] < 3e-10  # 1.03e-10 with the PI step control (rtol 1e-10)
    _figures_exist(s)


def test_scenario3_misaligned_violin(full_runs):
    s = full_runs["misaligned_violin"]
    assert s["equilibrium_error"] < 1e-6  # the paper's non-trivial equilibrium
    assert abs(s["flutter_vs_paper"]) < 2e-4  # and its flutter load ~ 78.276
    assert s["flutter_load"] == pytest.approx(78.269, abs=5e-4)
    perfect, imperfect = s["perfect"], s["imperfect"]
    assert perfect["return_residual"] < 1e-5
    assert imperfect["detrended_residual"] < 5e-4  # periodic up to the slow drift
    assert imperfect["amplitudes"][1] == pytest.approx(0.32, abs=5e-3)  # smaller oscillations
    assert perfect["amplitudes"][1] == pytest.approx(0.67, abs=5e-3)
    assert imperfect["amplitudes"][0] < perfect["amplitudes"][0]
    assert perfect["symmetry"] < 0.01 < 0.1 < imperfect["symmetry"]  # symmetry lost
    assert abs(perfect["centers"][1]) < 1e-5
    assert imperfect["centers"][1] == pytest.approx(0.83, abs=5e-3)
    assert s["amplitude_drift_per_period"] == pytest.approx(-0.009, abs=5e-4)
    assert s["X_star"] == pytest.approx(0.358, abs=5e-4)
    for r in (perfect, imperfect):
        assert r["ledger_closure"] < 1e-8
    _figures_exist(s)


def test_scenario4_hopf_ramp_sqrt_growth(full_runs):
    s = full_runs["hopf_ramp"]
    assert s["exponent"] == pytest.approx(0.507, abs=5e-4)
    lo, hi = s["amplitude_over_prediction_near"]
    assert 0.99 < lo <= hi < 1.0  # the normal form close to F_cr
    assert s["n_cycles_fitted"] >= 50
    assert s["ledger_closure"] < 1e-8
    _figures_exist(s)


def test_scenario5_locomotion_two_fmus(full_runs):
    s = full_runs["locomotion"]
    A, B = s["A (same column)"], s["B (other column)"]
    for r in (A, B):
        assert r["X_error"] < 2e-7  # chi(tau) of the free column, whatever the driven column
        assert r["Xdot_error"] < 1e-12
        assert abs(r["mean_velocity"] / s["free"]["mean_velocity"] - 1) < 1e-6
        assert r["ledger_closure"] < 1e-6
    assert B["F"] < 0 < s["free"]["F"]  # a load opposing the motion, dragged at the same velocity
    assert B["actuator_work"] == pytest.approx(355, abs=0.5)  # by the actuators
    assert B["p_difference"] > 50.0  # the reaction differs
    assert A["p_difference"] < 1e-5 * abs(s["free"]["p_mean_cycle"])  # the same column: the same
    assert A["torque_max"] < 1e-3 and A["torque_max"] < 1e-4 * B["torque_max"]  # and no torque
    assert s["free"]["ledger_closure"] < 1e-8
    _figures_exist(s)


def test_demo_runs_the_headline_case_on_both_fmus(fmu_dir, out, monkeypatch, capsys):
    from nhfmu.scenarios.demo import run_demo

    monkeypatch.setattr(fmus, "FMU_DIR", fmu_dir)
    assert run_demo(out=out, progress=False) == 0
    text = capsys.readouterr().out
    assert "flutter load" in text and "divergence load" in text and "supercritical" in text
    # for a reader who has not read the paper: why p_cr and F are one number, the load the
    # eigenvalues are at, what dRe(lambda)/dF, l1 and the ledger's closure are
    flat = " ".join(text.split())
    assert "p_cr = 76.337970 N (at F = 76.337970 N)" in flat
    assert "a dead load is carried whole, so p = F and the two numbers are one" in flat
    assert "eigenvalues at the case's F = 83.9718 N:" in flat
    assert "dRe(lambda)/dF how fast the pair's growth rate" in flat
    assert "l1 (the first Lyapunov coefficient" in flat and "l1 < 0, supercritical" in flat
    assert "energy ledger closure: how far E_kin + E_pot + E_diss - W_in" in flat
    assert "limit_cycles.png" in text and (out / "limit_cycles.png").exists()
    assert "pythonfmu FMU wall time" in text and "native FMU wall time" in text
    independent, wrappers = text.split("independent implementation, 0 to 60 s")[1].split(
        "the same case on the native FMU"
    )
    assert "nhfmu.physics.dynamics" in independent  # says what it compares
    relative = float(independent.split("relative to that state's range")[1].split()[0])
    # two implementations and two integrators (C at the FMU's rtol, scipy at 1e-10): they differ,
    # by 3e-8 of the range, not by nothing
    assert 1e-10 < relative < 1e-6
    assert float(wrappers.split("largest difference of the two FMUs")[1].split()[0]) == 0.0


def test_demo_comparison_sees_a_difference():
    """largest_difference reports the largest state difference (a shifted omega[2] shows up), and
    the library's run it compares with sees a change of the physics (c_i 1.5 -> 1.6 in 10 s)."""
    from nhfmu.scenarios.demo import STATES, largest_difference, library_run
    from nhfmu.scenarios.limit_cycles import headline

    t = np.linspace(0.0, 10.0, 101)
    res = {"time": t, **{n: np.sin(t + k) for k, n in enumerate(STATES)}}
    other = dict(res, **{"omega[2]": res["omega[2]"] + 1e-3})
    both = largest_difference(res, other)
    assert both["largest_difference_of"] == "omega[2]"
    assert both["largest_difference"] == pytest.approx(1e-3)
    assert both["relative"] == pytest.approx(1e-3 / np.ptp(res["omega[2]"]))
    params = headline("skate")[0]
    changed = largest_difference(library_run(params, t), library_run(params.replace(ci=1.6), t))
    assert changed["relative"] > 1e-4


def test_every_scenario_plot_names_its_quantities_and_units(full_runs, drawn_figures):
    """The scenarios' plots (the demo's among them), as drawn: every axis that prints numbers has
    a label naming the quantity and its unit, no legend covers a reference line."""
    problems = {}
    for summary in full_runs.values():
        for path in summary["figures"]:
            assert path in drawn_figures, path
            problems.update({path: drawn_figures[path]} if drawn_figures[path] else {})
    assert problems == {}, "\n".join(f"{p}: {q}" for p, q in problems.items())


def test_ledger_helper_detects_a_leak():
    t = np.linspace(0, 1, 11)
    res = {"E_kin": np.zeros(11), "E_pot": -t, "E_diss": t, "W_in": np.zeros(11)}
    assert ledger(res)["closure"] < 1e-15
    res["E_diss"] = 0.9 * t
    assert ledger(res)["closure"] > 0.05


def test_summary_explains_p_equals_f_only_where_it_holds():
    """p = F on the straight column under a dead load; the misaligned violin bow's reaction
    differs from F, and the summary does not claim otherwise."""
    import nhfmu
    from nhfmu.analysis.summary import summary_text

    bent = nhfmu.analyze(nhfmu.default_parameters().replace({"constraint": "violin", "beta0": 0.2}))
    assert abs(bent["flutter_load"] - bent["critical_control"]["flutter"]) > 1.0
    text = " ".join(summary_text(bent, explain=True).split())
    assert "p_cr is the compressive reaction p of the end constraint" in text
    assert "p = F" not in text
    assert "p_cr is" not in summary_text(bent)  # nhfmu analyze: the numbers only


def test_progress_bars_draw_only_on_a_terminal(capsys, monkeypatch):
    """Piped (stderr not a terminal) a bar writes nothing, not a carriage return per update into
    the log; on a terminal it draws. Every bar of nhfmu is progress.terminal_bar."""
    import io
    import re
    import sys

    from nhfmu.figures.base import Task
    from nhfmu.figures.gallery import execute

    with progress.progress_bar(3.0, "piped") as bar:
        bar.update(3)
    assert execute([Task("one", int), Task("two", float)], scheduler="serial") == {
        "one": 0,
        "two": 0.0,
    }
    assert capsys.readouterr().err == ""

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    with progress.progress_bar(3.0, "drawn") as bar:
        bar.update(3)
    assert "\r" in terminal.getvalue() and "drawn" in terminal.getvalue()
    package = Path(progress.__file__).resolve().parents[1]
    users = [
        str(f.relative_to(package))
        for f in package.rglob("*.py")
        if re.search(r"\btqdm\(", f.read_text())
    ]
    assert users == ["scenarios/progress.py"]


def test_an_fmu_path_has_one_form_built_or_found(tmp_path, monkeypatch, capsys):
    """The folder as given (relative here), whether the FMU was just built or found: the demo's
    'FMUs:' line mixed a built FMU's absolute path with a found one's relative path."""
    monkeypatch.chdir(tmp_path)
    built = fmus.ensure_fmu("native", 1, folder="fmus")
    found = fmus.ensure_fmu("native", 1, folder="fmus")
    assert built == found == Path("fmus") / "NonholonomicColumnNative_N1.fmu"
    assert "building fmus/NonholonomicColumnNative_N1.fmu" in capsys.readouterr().out
