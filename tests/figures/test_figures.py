"""``nhfmu figures --quick`` once, on a LocalCluster of two workers reached by its scheduler's
address; then every figure's numbers against the paper (to the digits it prints) or against an
independent computation, and the files, the gallery and the table of
docs/reproducing-the-paper.md."""

import math
from pathlib import Path

import numpy as np
import pytest

from nhfmu.analysis.lyapunov import lyapunov_coefficient
from nhfmu.errors import ParameterError
from nhfmu.figures import registry
from nhfmu.figures.base import Settings
from nhfmu.figures.gallery import execute, paper_table_markdown, run_figures

DOCS = Path(__file__).resolve().parents[2] / "docs"
PAGE = DOCS / "reproducing-the-paper.md"

#: numbers where the model and the paper differ beyond the digits printed, with the relative
#: tolerance and the reason (each also checked independently below)
KNOWN = {
    "crossing speed dRe(lambda)/dF": 4e-4,  # implicit differentiation agrees to 1e-6 (test_hopf)
    "first Lyapunov coefficient l1, skate": 0.02,  # the paper's Mathematica value
    "first Lyapunov coefficient l1, violin bow": 0.02,
    "l1 = 0 at ci (xi_hat, skate)": 5e-3,  # ... and so its zeros
    "l1 = 0 at ce (xi_hat, skate)": 6e-3,
    "flutter load of that equilibrium": 2e-4,  # the exact (L - X) sin beta0 coupling
}


@pytest.fixture(scope="module")
def quick(tmp_path_factory, fmu_dir):
    from distributed import Client, LocalCluster

    from nhfmu.analysis.sweep import workers_import_this_nhfmu

    out = tmp_path_factory.mktemp("figures")
    with (  # the workers import this nhfmu whatever earlier tests left on sys.path
        workers_import_this_nhfmu(),
        LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster,
        Client(cluster),
    ):
        rendered = run_figures(
            out, quick=True, scheduler=cluster.scheduler_address, fmu_dir=fmu_dir, progress=False
        )
    return out, {r.number: r for r in rendered}


def numbers(figure):
    return {n.quantity: n for n in figure.numbers}


def test_every_result_figure_is_made_with_its_files_and_gallery(quick):
    out, figures = quick
    assert sorted(figures) == [3, 7, 8, 9, 10, 11, 12, 13, 14, 15]
    gallery = (out / "gallery.md").read_text()
    for figure in figures.values():
        assert figure.pngs and figure.csvs
        for png in figure.pngs:
            assert png.stat().st_size > 20_000 and png.name in gallery
            assert png.name.startswith(f"fig{figure.number:02d}_")
        for csv in figure.csvs:
            header, *rows = csv.read_text().splitlines()
            assert len(header.split(",")) >= 3 and len(rows) >= 10
        assert figure.caption in gallery


def test_numbers_agree_with_the_paper_to_the_digits_it_prints(quick):
    _, figures = quick
    compared = 0
    for figure in figures.values():
        for n in figure.numbers:
            if n.reference is None:
                continue
            compared += 1
            if n.quantity in KNOWN:
                assert float(n.value) == pytest.approx(n.reference, rel=KNOWN[n.quantity])
                assert not n.agrees  # documented as a difference, so it must be one
            else:
                assert n.agrees, (figure.number, n.quantity, n.value, n.paper)
    assert compared >= 26


def test_fig3_motion_reproduces_the_fmu_cycle_of_fig12(quick):
    """The library's DOP853 run and the FMU's co-simulation of the same case: same period and
    mean velocity; the tip stops at the corners of its path."""
    _, figures = quick
    motion = figures[3].results["fig3:motion"]
    fmu = figures[12].results["fig12:skate"]
    assert motion["period"] == pytest.approx(fmu["period"], rel=1e-5)
    assert motion["mean_velocity"] == pytest.approx(fmu["mean_velocity"], rel=1e-4)
    assert motion["return_residual"] < 1e-3 and motion["tip_speed_ratio"] < 0.01


def test_fig7_the_drawn_equilibria_are_the_finder_s(quick):
    _, figures = quick
    from nhfmu.analysis.equilibrium_set import equilibria
    from nhfmu.figures.equilibria import case

    upper, lower = (figures[7].results[f"fig7:{k}"] for k in ("upper", "lower"))
    again = equilibria(case(1.5), 0.0, math.pi / 2, max_hinge_rotation=math.pi)
    assert [e.p for e in lower["equilibria"]] == [e.p for e in again]
    found = numbers(figures[7])
    assert found["upper case: equilibria found (hinges <= half a turn)"].value == len(
        upper["equilibria"]
    )
    assert upper["params"].Delta * upper["params"].K == pytest.approx(0.1)  # K L Delta / k
    csv = figures[7].csvs[0].read_text().splitlines()
    assert len(csv) == 1 + len(upper["equilibria"]) + len(lower["equilibria"])


def test_fig8_fig9_critical_loads_three_ways_and_the_paper_s_exact_forms(quick):
    _, figures = quick
    for number in (8, 9):
        r = figures[number].results[f"fig{number}:loci"]
        np.testing.assert_allclose(r["numeric"], r["closed_form"], rtol=1e-9)
        np.testing.assert_allclose(r["state_space"], r["closed_form"], rtol=1e-9)
    undamped = figures[8].results["fig8:loci"]["closed_form"]
    s = math.sqrt(120482)
    np.testing.assert_allclose(undamped, [20 / 723 * (3102 - s), 20 / 723 * (3102 + s)], rtol=1e-13)
    damped = figures[9].results["fig9:loci"]
    assert damped["closed_form"][0] == pytest.approx(
        64 / 723 * 1.5**2 + 4410529058 / 57927483, rel=1e-13
    )
    # below P_0 every undamped eigenvalue is on the imaginary axis; past D_0 one is real > 0
    lam, p = figures[8].results["fig8:loci"]["eigenvalues"], figures[8].results["fig8:loci"]["p"]
    assert np.max(np.abs(lam[p < undamped[0] - 0.5].real)) < 1e-9
    assert np.all(lam[p > undamped[1] + 0.5].real.max(axis=1) > 0.1)


def test_fig10_phi_bar_and_limits_from_the_paper_s_closed_forms(quick):
    _, figures = quick
    m = figures[10].results["fig10:maps"]
    (bar3, top3), (bar1, top1) = m["phi_bar"]
    sm3, sm1 = m["phi_bar_supplementary"]
    assert bar3 == pytest.approx(sm3, abs=1e-6) and bar1 == pytest.approx(sm1, abs=1e-6)
    assert top3 == pytest.approx(m["P0"], rel=1e-12) and top1 == pytest.approx(m["P0"], rel=1e-12)
    assert m["singles"]["ctL"] == pytest.approx(24902 / 479, rel=1e-12)
    assert m["singles"]["crL"] == pytest.approx(12694 / 247, rel=1e-12)
    assert m["ce_infinite"] == pytest.approx(4 * (50 + 8) / 5, rel=1e-6)
    assert max(m["independence"]) < 1e-9  # viscosity-independent Ziegler paradox
    assert np.all(m["limit_ci_ce"] <= m["P0"] * (1 + 1e-12))  # never above P_0


def test_fig11_spring_loading(quick):
    _, figures = quick
    s = figures[11].results["fig11:run"]
    assert s["flutter_state_space"] == pytest.approx(s["flutter_load"], rel=1e-6)
    assert s["initial_spring_force"] == pytest.approx(8.0)
    assert s["initial_spring_force"] > 2 * s["flutter_load"]
    assert s["growth"] > 1e5 and s["final_spring_force"] < 0.1 * s["flutter_load"]
    assert s["decay"] < 1e-2


def test_fig12_cycles_differ_at_the_same_critical_load(quick):
    _, figures = quick
    skate, violin = (figures[12].results[f"fig12:{c}"] for c in ("skate", "violin"))
    for c in (skate, violin):
        assert c["return_residual"] < 1e-3 and c["mean_velocity_spread"] < 1e-3
    assert abs(skate["period"] - violin["period"]) > 0.1
    assert abs(skate["amplitudes"][1] - violin["amplitudes"][1]) > 0.5


def test_fig13_sign_changes_and_the_simulation_verdict(quick):
    _, figures = quick
    r = figures[13].results
    for key, scan in r.items():
        if ":run:" in key:
            continue
        for root in scan.sign_changes:  # true zeros, not jumps
            xi, constraint, source = scan.xi, scan.constraint, scan.source
            assert abs(lyapunov_coefficient(xi, constraint, source, root)) < 1e-8
    assert r["fig13:xi_hat:violin:ci"].sign_changes == ()
    assert r["fig13:xi_hat:skate:ci"].sign_changes[0] == pytest.approx(22.114, abs=1e-3)
    runs = {k: v for k, v in r.items() if ":run:" in k}
    assert runs["fig13:run:15:0.5"].lyapunov < 0 < runs["fig13:run:30:0.5"].lyapunov
    assert runs["fig13:run:15:0.5"].growth < 0.8  # supercritical: a large start decays
    assert runs["fig13:run:30:0.05"].growth < 1.0  # subcritical: a small start decays ...
    assert runs["fig13:run:30:0.45"].growth < 1.0 < runs["fig13:run:30:0.5"].growth  # ... a large
    assert 0.45 < runs["fig13:run:30:0.5"].unstable_cycle < 0.5  # one grows: the cycle between


def test_fig14_misaligned_violin(quick):
    _, figures = quick
    s = figures[14].results["fig14:run"]
    assert s["imperfect"]["amplitudes"][1] < s["perfect"]["amplitudes"][1]
    assert s["perfect"]["symmetry"] < 0.01 < 0.1 < s["imperfect"]["symmetry"]


def test_paper_page_carries_the_paper_table_and_the_gallery(quick):
    """docs/reproducing-the-paper.md: the table of the paper's numbers, regenerated here (it does
    not depend on --quick), and every picture of the committed full run."""
    _, figures = quick
    page = PAGE.read_text()
    assert paper_table_markdown(list(figures.values())) in page, (
        "docs/reproducing-the-paper.md: regenerate the paper table "
        "(nhfmu.figures.gallery.paper_table_markdown)"
    )
    for figure in figures.values():
        for png in figure.pngs:
            committed = DOCS / "figures" / png.name
            assert f"](figures/{png.name})" in page and committed.stat().st_size > 20_000


def test_serial_and_cluster_give_the_same_results(quick):
    _, figures = quick
    (ziegler,) = registry.select(["ziegler"])
    serial = execute(ziegler.tasks(Settings(quick=True)), "serial", progress=False)
    for key, value in serial.items():
        np.testing.assert_array_equal(value["ci_ce"], figures[10].results[key]["ci_ce"])


def test_every_axis_names_its_quantity_and_unit(quick, drawn_figures):
    """Every figure of the registry (the paper's, and any that joins it), as drawn: each axis that
    prints numbers has a label naming the quantity and its unit ([1]: dimensionless), and no
    legend covers a reference line (Fig. 11's flutter load)."""
    _, figures = quick
    problems = {}
    for figure in registry.FIGURES:
        for png in figures[figure.number].pngs:
            assert str(png) in drawn_figures, png
            problems.update({png.name: drawn_figures[str(png)]} if drawn_figures[str(png)] else {})
    assert problems == {}, "\n".join(f"{p}: {q}" for p, q in problems.items())


def test_the_animation_names_its_axes(tmp_path, drawn_figures):
    from nhfmu.figures.evolution import animate
    from nhfmu.physics.parameters import default_parameters

    before = set(drawn_figures)
    animate(default_parameters(2), tmp_path / "column.gif", duration=1.0, frame_step=0.5)
    frames = [key for key in set(drawn_figures) - before if key.startswith("<frame")]
    assert frames and all(drawn_figures[key] == [] for key in frames), drawn_figures[frames[0]]


def test_no_csv_writes_minus_zero(quick, tmp_path):
    """-0.0 (a product with a zero, a negated zero) is written 0."""
    from nhfmu.figures.base import write_table
    from nhfmu.scenarios.output_files import write_csv

    table = write_table(tmp_path / "t.csv", ["a", "b"], [[-0.0, -1e-300], [np.float64(-0.0), 1.0]])
    assert table.read_text().splitlines()[1:] == ["0,-1e-300", "0,1"]
    columns = write_csv(tmp_path / "c.csv", {"a": np.array([-0.0, 2.0]), "b": -np.zeros(2)})
    assert columns.read_text().splitlines()[1:] == ["0,0", "2,0"]
    _, figures = quick
    for figure in figures.values():
        for csv in figure.csvs:
            for row in csv.read_text().splitlines():
                assert "-0" not in row.split(","), (csv.name, row)


# --- each figure's case, pinned to the paper ---------------------------------------------------
#: the paper's parameter groups xi = [d~, M~_L, I~_rL, k~_1] (Sec. 4, 5)
XI_HAT, XI_BAR, XI_TILDE = (0.5, 15.0, 15.0, 50.0), (0.5, 1.0, 0.0, 10.0), (0.5, 1.0, 0.0, 1.0)
#: F~_cr of xi^ with c~_i = 1.5 as the paper prints it (Secs. 4 and 6: 76.338)
F_CR = 76.338
#: each figure's case as the paper's caption and text state it (LaTeX source in
#: /work/shared/paper/), and, marked "documented", what the paper leaves open and the figure's
#: module, caption and the README fix: N, constraint, loading, xi, c = [c~_tL, c~_rL, c~_i, c~_e],
#: the load (F~; or K~ and Delta~), beta0, the start (theta(0), thetadot(0))
PAPER_CASES = {
    # Sec. 2 text: a double pendulum, skate, a dead force "selected within the flutter region";
    # documented: the case of Fig. 12 (nhfmu/figures/evolution.py)
    3: dict(
        N=2,
        constraint="skate",
        loading="dead",
        xi=XI_HAT,
        c=(0, 0, 1.5, 0),
        F=1.1 * F_CR,
        beta0=0.0,
        start=((0, 0), (0.01, 0.01)),
    ),
    # caption: N = 7, skate, spring (condition A), X^QS = 0, K L Delta / k = 0.1 at beta0 = pi/4
    # and 1.5 at pi/2; documented: equal k_i = k, the library's N = 7 masses, c_i = 1.5, K = 100
    7: dict(
        N=7,
        constraint="skate",
        loading="spring",
        k=(1.0,) * 7,
        m=(1 / 7,) * 7,
        d=0.5,
        ML=15.0,
        IrL=15.0,
        c=(0, 0, 1.5, 0),
        K=100.0,
        cases={"upper": (0.1, math.pi / 4), "lower": (1.5, math.pi / 2)},
    ),
    # caption: the undamped double pendulum, spring loading, d~ = 1/2, M~_L = I~_rL = 15, k~_1 = 50
    8: dict(N=2, loading="spring", xi=XI_HAT, c=(0, 0, 0, 0), beta0=0.0),
    # caption: the same with c~_i = 1.5 and c~_e = c~_tL = c~_rL = 0
    9: dict(N=2, loading="spring", xi=XI_HAT, c=(0, 0, 1.5, 0), beta0=0.0),
    # caption: a double visco-elastic pendulum (xi^, Sec. 5), c~_i = r cos phi_3, c~_e = r sin phi_3
    # (left), c~_tL = r cos phi_1, c~_rL = r sin phi_1 (right)
    10: dict(xi=XI_HAT),
    # Sec. 6 text: N = 3, skate, spring, xi-bar = [1/2, 1, 0, 10], K~ = 40, Delta~ = 0.2,
    # c~_i = 0.2, theta_i(0) = 1e-7, thetadot_i(0) = 0
    11: dict(
        N=3,
        constraint="skate",
        loading="spring",
        xi=XI_BAR,
        c=(0, 0, 0.2, 0),
        K=40.0,
        Delta=0.2,
        beta0=0.0,
        start=((1e-7,) * 3, (0.0,) * 3),
    ),
    # Sec. 6 text: both constraints, dead load F~ = 1.1 F~_cr (F~_cr = 76.338), xi^,
    # c~_i = 1.5, theta_i(0) = 0, thetadot_i(0) = 1e-2
    12: dict(
        N=2,
        loading="dead",
        xi=XI_HAT,
        c=(0, 0, 1.5, 0),
        F=1.1 * F_CR,
        beta0=0.0,
        start=((0, 0), (0.01, 0.01)),
    ),
    # caption: xi^ and xi~ = [1/2, 1, 0, 1], skate and violin bow, one damping source at a time
    13: dict(
        xi={"xi_hat": XI_HAT, "xi_tilde": XI_TILDE},
        constraints=("skate", "violin"),
        sources=("ctL", "crL", "ci", "ce"),
    ),
    # caption and Sec. 6.2: N = 2, violin bow, beta0 = pi/100, F~ = 80, xi^, c~_i = 1.5, from
    # theta^QS with thetadot_i(0) = 1e-2
    14: dict(
        N=2,
        constraint="violin",
        loading="dead",
        xi=XI_HAT,
        c=(0, 0, 1.5, 0),
        F=80.0,
        beta0=math.pi / 100,
    ),
}


def as_groups(params) -> dict:
    """A parameter set in the paper's dimensionless groups, computed here from its fields (with
    the length L, the bar mass M and k = k_2 one each, asserted, the groups are the numbers)."""
    L, M = sum(params.l), sum(params.m)
    k = params.k[1] if params.N > 1 else params.k[0]
    assert (L, M, k) == pytest.approx((1.0, 1.0, 1.0))
    assert len(set(params.l)) == 1 and len(set(params.m)) == 1  # uniform bars
    d = {di / li for di, li in zip(params.d, params.l, strict=True)}
    assert len(d) == 1
    return dict(
        N=params.N,
        constraint=params.constraint,
        loading=params.loading,
        xi=(d.pop(), params.ML, params.IrL, params.k[0]),
        k=tuple(params.k),
        c=(params.ctL, params.crL, params.ci, params.ce),
        F=params.F,
        K=params.K,
        Delta=params.Delta,
        beta0=params.beta0,
    )


def assert_case(params, pinned: dict, load_digits: float = 1e-12):
    """The fields of ``pinned`` that a parameter set has, compared with it."""
    groups = as_groups(params)
    for name in ("N", "constraint", "loading"):
        if name in pinned:
            assert groups[name] == pinned[name], name
    for name in ("xi", "c", "k"):
        if name in pinned:
            np.testing.assert_allclose(groups[name], pinned[name], rtol=1e-12, err_msg=name)
    for name in ("K", "Delta", "beta0"):
        if name in pinned:
            assert groups[name] == pytest.approx(pinned[name], rel=1e-12, abs=1e-15), name
    if "F" in pinned:  # as printed: 1.1 x 76.338 to the digits of 76.338
        assert groups["F"] == pytest.approx(pinned["F"], abs=load_digits), "F"


def test_each_figure_draws_the_paper_s_case(quick):
    """Every figure's case (read back from its results) is the one its caption and the paper's
    text state, from the table above, written from the paper independently of the figures'
    modules."""
    _, figures = quick
    assert set(PAPER_CASES) <= set(figures)
    r = {n: figures[n].results for n in PAPER_CASES}
    # Fig. 3 (F = 1.1 F_cr to the paper's digits of F_cr)
    motion = r[3]["fig3:motion"]
    assert_case(motion["params"], PAPER_CASES[3], load_digits=1.1 * 5e-4)
    start_theta, start_omega = PAPER_CASES[3]["start"]
    np.testing.assert_array_equal(motion["theta"][0], start_theta)
    np.testing.assert_allclose(motion["omega"][0], start_omega, rtol=1e-12)
    # Fig. 7: both cases, K L Delta / k and beta0, X = 0
    pinned = PAPER_CASES[7]
    for name, (load, beta0) in pinned["cases"].items():
        solved = r[7][f"fig7:{name}"]
        params = solved["params"]
        assert_case(params, {k: v for k, v in pinned.items() if k not in ("m", "d", "ML", "IrL")})
        np.testing.assert_allclose(params.m, pinned["m"], rtol=1e-12)
        assert {di / li for di, li in zip(params.d, params.l, strict=True)} == {pinned["d"]}
        assert (params.ML, params.IrL) == (pinned["ML"], pinned["IrL"])
        assert params.K * params.length * params.Delta / params.k[1] == pytest.approx(load)
        assert solved["beta0"] == beta0
        assert all(e.X == 0.0 for e in solved["equilibria"])
    # Figs. 8, 9
    for number in (8, 9):
        assert_case(r[number][f"fig{number}:loci"]["params"], PAPER_CASES[number])
    # Fig. 10
    assert r[10]["fig10:maps"]["xi"] == pytest.approx(PAPER_CASES[10]["xi"])
    # Fig. 11 and its start
    s = r[11]["fig11:run"]
    assert_case(s["params"], PAPER_CASES[11])
    start_theta, start_omega = PAPER_CASES[11]["start"]
    for i in range(3):
        assert s["res"][f"theta[{i + 1}]"][0] == pytest.approx(start_theta[i], rel=1e-12)
        assert s["res"][f"omega[{i + 1}]"][0] == start_omega[i]
    # Fig. 12, both constraints, and the start
    for constraint in ("skate", "violin"):
        c = r[12][f"fig12:{constraint}"]
        assert_case(c["params"], dict(PAPER_CASES[12], constraint=constraint), 1.1 * 5e-4)
        start_theta, start_omega = PAPER_CASES[12]["start"]
        for i in range(2):
            assert c["res"][f"theta[{i + 1}]"][0] == start_theta[i]
            assert c["res"][f"omega[{i + 1}]"][0] == pytest.approx(start_omega[i], rel=1e-12)
    # Fig. 13: every xi, constraint and single source, the other three null
    pinned = PAPER_CASES[13]
    scans = {k: v for k, v in r[13].items() if ":run:" not in k}
    expected = {
        (name, constraint, source)
        for name in pinned["xi"]
        for constraint in pinned["constraints"]
        for source in pinned["sources"]
    }
    assert {tuple(k.split(":")[1:]) for k in scans} == expected
    for key, scan in scans.items():
        assert tuple(scan.xi) == pytest.approx(pinned["xi"][key.split(":")[1]])
    # Fig. 14: the misaligned violin bow, from its equilibrium
    s = r[14]["fig14:run"]
    assert_case(s["params"], PAPER_CASES[14])
    imperfect = s["runs"]["imperfect"]
    assert imperfect["theta[1]"][0] == pytest.approx(s["equilibrium"][0], abs=1e-12)
    assert imperfect["omega[1]"][0] == pytest.approx(0.01, rel=1e-12)


def test_each_figure_prints_a_number_computed_independently(quick):
    """At least one printed number of every figure against a value computed here another way:
    a closed form of the paper, a root found separately, another implementation."""
    from scipy.optimize import root

    from nhfmu.analysis.stability import critical_loads
    from nhfmu.physics.parameters import from_dimensionless

    _, figures = quick
    # Fig. 3: the library's period of the cycle, against the FMU's co-simulation of Fig. 12
    fmu_period = figures[12].results["fig12:skate"]["period"]
    assert numbers(figures[3])["period of the limit cycle [s]"].value == pytest.approx(
        fmu_period, abs=5e-5
    )
    # Fig. 7: the near-straight equilibrium of the upper case, by scipy's root on the equations
    # written out here from the straight column, for the case of the table
    theta_1, theta_7, p = (
        float(v)
        for v in numbers(figures[7])["upper case #1: theta_1, theta_7 [rad]; reaction p [N]"]
        .value.replace(";", ",")
        .split(",")
    )
    k, l, beta0, P = np.append(np.ones(7), 0.0), np.full(7, 1 / 7), math.pi / 4, 0.1

    def equations(z):  # the hinge rows (k_8 = 0 beyond the tip) and the X row, K Delta = 0.1
        theta, reaction = z[:7], z[7]
        hinge = np.append(np.diff(np.concatenate([[0.0], theta])), 0.0)
        phi = theta[-1] + beta0
        moments = k[:7] * hinge[:7] - k[1:] * hinge[1:] + reaction * l * np.sin(phi - theta)
        return np.append(moments, -P + reaction * math.cos(phi))

    z = root(equations, np.append(np.zeros(7), P), tol=1e-13).x
    assert (z[0], z[6], z[7]) == pytest.approx((theta_1, theta_7, p), abs=5e-5)
    # Figs. 8, 9: the paper's exact forms (Supplementary Material)
    s = math.sqrt(120482)
    assert numbers(figures[8])["flutter load P_0 (undamped)"].value == pytest.approx(
        20 / 723 * (3102 - s), abs=5e-7
    )
    assert numbers(figures[9])["flutter load P_d (c_i = 1.5)"].value == pytest.approx(
        64 / 723 * 1.5**2 + 4410529058 / 57927483, abs=5e-7
    )
    # Fig. 10: a point of the map by the numeric eigenvalue search on the full model
    m = figures[10].results["fig10:maps"]
    i, j = len(m["r"]) // 3, len(m["phi"]) // 2
    radius, angle = m["r"][i], m["phi"][j]
    numeric = critical_loads(
        from_dimensionless(
            XI_HAT, (0, 0, radius * math.cos(angle), radius * math.sin(angle)), loading="spring"
        )
    ).flutter
    assert m["ci_ce"][i, j] == pytest.approx(numeric, rel=1e-8)
    assert numbers(figures[10])["P_d: c_tL alone (any r)"].value == pytest.approx(
        24902 / 479, abs=5e-7
    )
    # Fig. 11: the flutter load of the table's case by the numeric search
    case_11 = from_dimensionless(XI_BAR, (0, 0, 0.2, 0), N=3, loading="spring", K=40.0, Delta=0.2)
    assert numbers(figures[11])["flutter load p_cr (numeric search)"].value == pytest.approx(
        critical_loads(case_11).flutter, abs=5e-5
    )
    # Fig. 12: F_cr by the N = 2 closed form (a dead load on the straight column: F = p)
    assert numbers(figures[12])["F_cr (both constraints)"].value == pytest.approx(
        64 / 723 * 1.5**2 + 4410529058 / 57927483, abs=5e-7
    )
    # Fig. 13: the normal form's unstable cycle at c~_i = 30 lies between the two simulated
    # starts that decay (0.45) and grow (0.50): another implementation, the time integration
    runs = figures[13].results
    assert runs["fig13:run:30:0.45"].growth < 1.0 < runs["fig13:run:30:0.5"].growth
    assert 0.45 < numbers(figures[13])["c_i = 30: unstable cycle |theta_1| (normal form)"].value
    assert numbers(figures[13])["c_i = 30: unstable cycle |theta_1| (normal form)"].value < 0.5
    # Fig. 14: the violin bow's explicit equilibrium, written out here: p = F / cos beta0,
    # k_1 theta_1 = -p L sin beta0, row 1: k_2 (theta_2 - theta_1) = k_1 theta_1 + p l_1 sin(...)
    F, beta0 = 80.0, math.pi / 100
    p = F / math.cos(beta0)
    t1 = -p * 1.0 * math.sin(beta0) / 50.0
    t2 = t1 + (50.0 * t1 + p * 0.5 * math.sin(beta0 - t1)) / 1.0
    assert numbers(figures[14])["equilibrium theta_1^QS"].value == pytest.approx(t1, abs=5e-7)
    assert numbers(figures[14])["equilibrium theta_2^QS"].value == pytest.approx(t2, abs=5e-7)


def test_unknown_figure_names_the_option():
    with pytest.raises(ParameterError, match="--only .*lyapunov"):
        registry.select(["fig99"])
