"""Beyond the paper (numbered 15 here): the continuum limit. The uniform skate column of N bars
(L = 1 m, mass 1 kg in all, k_i = N N m/rad so that k_i l_i = EI = 1 N m^2, no tip device,
beta0 = 0: the paper's Beck comparison, docs/reproducing-the-paper.md) tends to Beck's column
under a follower force as N grows: the flutter load to 20.05 EI/L^2 undamped, and to about 10.94
for a vanishing hinge (Kelvin-Voigt-like) damping, the Ziegler paradox of the continuum.

Per N: the flutter load and the frequency of the critical pair (``critical_loads``, the pencil's
eigenvalues), undamped and with c_i = 1e-3 N m s/rad, and the Hopf type of the damped column
(``hopf_point``: super- or subcritical, or "not trusted"); and undamped the uniform-rod case, whose
bars carry the rotary inertia of a uniform bar, J_i = m_i l_i^2 / 12, which the paper's point masses
leave out. The limit N -> infinity by Richardson extrapolation in 1/N over the three largest N
(errors a/N + b/N^2 removed), and the rate of convergence: the exponent r of |p(N) - limit| ~ N^-r
over those N.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.hopf import hopf_point
from ..analysis.stability import critical_loads, linear_model
from ..physics.parameters import Parameters, default_parameters, rod_inertia
from . import base

#: the chains of the figure (and of ``--quick``)
BARS = (2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 25, 32, 40, 50, 64, 80, 100, 128, 160, 200)
QUICK_BARS = (2, 4, 8, 16, 32)
#: the vanishing hinge damping of the second series (N m s/rad)
SMALL_DAMPING = 1e-3
#: Beck's continuum flutter load, undamped (EI/L^2)
BECK = 20.05


#: the curves: (hinge damping c_i, bars with a uniform rod's rotary inertia)
SERIES = ((0.0, False), (SMALL_DAMPING, False), (0.0, True))


def uniform_column(N: int, ci: float, rod: bool = False) -> Parameters:
    """N uniform bars, k_i l_i = EI = 1, no tip device, beta0 = 0, hinge damping ``ci`` only;
    ``rod``: each bar a uniform rod, J_i = m_i l_i^2 / 12 about its centre (its mass point)."""
    params = default_parameters(N).replace(k=[float(N)] * N, ML=0.0, IrL=0.0, ci=ci, ce=0.0)
    return params.replace(J=rod_inertia(params)) if rod else params


def flutter_point(N: int, ci: float, rod: bool = False) -> dict:
    """The flutter load of the uniform column and its frequency; with damping the Hopf type."""
    params = uniform_column(N, ci, rod)
    load = critical_loads(params, divergence=False).flutter
    if load is None:
        return {
            "N": N, "ci": ci, "rod": rod, "load": float("nan"), "omega": float("nan"), "type": "",
        }  # fmt: skip
    if ci == 0.0:  # the pair meets on the imaginary axis at the load: its frequency there
        lam = linear_model(params.replace(F=load * (1 + 1e-9))).pencil().low_eigenvalues(8)
        omega = float(np.abs(lam[np.argmax(lam.real)].imag))
        kind = ""
    else:
        hopf = hopf_point(params, load)
        omega, kind = hopf.omega, hopf.kind
    return {"N": N, "ci": ci, "rod": rod, "load": float(load), "omega": float(omega), "type": kind}


def richardson(Ns, values) -> float:
    """The limit of values(N) = v + a/N + b/N^2 through the last three points."""
    h = 1.0 / np.asarray(Ns[-3:], dtype=float)
    A = np.column_stack([np.ones(3), h, h * h])
    return float(np.linalg.solve(A, np.asarray(values[-3:], dtype=float))[0])


def convergence_rate(Ns, values, limit: float) -> float:
    """r of |values(N) - limit| ~ N^-r, fitted over the last three points."""
    errors = np.abs(np.asarray(values[-3:], dtype=float) - limit)
    return float(-np.polyfit(np.log(np.asarray(Ns[-3:], dtype=float)), np.log(errors), 1)[0])


def _key(N: int, ci: float, rod: bool) -> str:
    return f"fig15:{N}:{ci}" + (":rod" if rod else "")


def _tasks(settings: base.Settings) -> list[base.Task]:
    bars = QUICK_BARS if settings.quick else BARS
    return [
        base.Task(_key(N, ci, rod), flutter_point, (N, ci, rod), cost=1e-3 * N + 0.1)
        for N in bars
        for ci, rod in SERIES
    ]


def _render(results: dict, settings: base.Settings, out: Path) -> base.Rendered:
    bars = QUICK_BARS if settings.quick else BARS
    series = {case: [results[_key(N, *case)] for N in bars] for case in SERIES}
    limits = {
        case: (
            richardson(bars, [r["load"] for r in rows]),
            richardson(bars, [r["omega"] for r in rows]),
        )
        for case, rows in series.items()
    }
    rates = {
        case: convergence_rate(bars, [r["load"] for r in rows], limits[case][0])
        for case, rows in series.items()
    }
    fig, axes = base.figure(1, 2, figsize=(13, 4.6))
    labels = {
        (0.0, False): "point masses, undamped",
        (SMALL_DAMPING, False): rf"point masses, $c_i$ = {SMALL_DAMPING:g} N m s/rad",
        (0.0, True): r"uniform rod ($J_i = m_i l_i^2/12$), undamped",
    }
    for case, rows in series.items():
        ci, rod = case
        N = np.array([r["N"] for r in rows])
        load, omega = np.array([r["load"] for r in rows]), np.array([r["omega"] for r in rows])
        style = dict(marker="s", ls="--", mfc="none") if rod else dict(marker="o", ls="-")
        for ax, values, limit, rate in (
            (axes[0], load, limits[case][0], f", error ~ N^-{rates[case]:.2f}"),
            (axes[1], omega, limits[case][1], ""),
        ):
            (line,) = ax.semilogx(
                N, values, ms=4, label=f"{labels[case]}: limit {limit:.3f}{rate}", **style
            )
            ax.axhline(limit, color=line.get_color(), ls=":", lw=1)
        if ci:
            for r in rows:
                marker = {"supercritical": "v", "subcritical": "^"}.get(r["type"], "x")
                axes[0].plot(r["N"], r["load"], marker, color="k", ms=6, mfc="none")
    axes[0].axhline(BECK, color="k", ls="--", lw=1, label=f"Beck's column {BECK}")
    axes[0].plot([], [], "v", color="k", mfc="none", label="Hopf: supercritical")
    axes[0].plot([], [], "^", color="k", mfc="none", label="Hopf: subcritical")
    axes[0].plot([], [], "x", color="k", label="Hopf: not trusted")
    axes[0].set_ylabel(r"flutter load $p_{cr}$ [N] ($EI/L^2$ = 1 N)")
    axes[1].set_ylabel(r"frequency $\omega$ of the critical pair [rad/s]")
    for ax in axes:
        ax.set_xlabel("number of bars N [1]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle(
        "Beyond the paper — the uniform skate column (k_i l_i = EI = 1, L = 1 m, 1 kg) tends to "
        "Beck's column",
        fontsize=11,
    )
    stem = out / "fig15_continuum_limit_beck"
    png = base.save(fig, stem.with_suffix(".png"))
    rows = [
        [r["N"], r["ci"], "uniform rod" if r["rod"] else "point masses", r["load"], r["omega"],
         r["type"]]
        for case in series for r in series[case]
    ]  # fmt: skip
    csv = base.write_table(
        stem.with_suffix(".csv"),
        ["N", "ci_Nms", "bars", "flutter_load_N", "omega_rad_s", "hopf"],
        rows,
    )
    (undamped, w_undamped), (damped, w_damped) = limits[(0.0, False)], limits[SERIES[1]]
    rod, w_rod = limits[(0.0, True)]
    note = f"Richardson over N = {', '.join(str(n) for n in bars[-3:])}"
    numbers = [
        base.Number("continuum flutter load, undamped", undamped, None, 3, f"Beck: {BECK}; {note}"),
        base.Number("its frequency (rad/s)", w_undamped, None, 3, note),
        base.Number(
            "its rate of convergence r (error ~ N^-r)", rates[(0.0, False)], None, 2, note
        ),
        base.Number(
            f"continuum flutter load, c_i = {SMALL_DAMPING:g}",
            damped,
            None,
            3,
            f"the known 10.94 for c_i -> 0; {note}",
        ),
        base.Number("its frequency (rad/s)", w_damped, None, 3, note),
        base.Number(
            "continuum flutter load, uniform rod (J = m l^2/12), undamped",
            rod,
            None,
            3,
            f"Beck: {BECK}; {note}",
        ),
        base.Number("its frequency (rad/s)", w_rod, None, 3, note),
        base.Number(
            "its rate of convergence r (error ~ N^-r)", rates[(0.0, True)], None, 2, note
        ),
    ]
    caption = (
        "Flutter load and frequency of the critical pair of the uniform skate column of N bars "
        "(k_i l_i = EI = 1, no tip device, beta0 = 0) against N: point masses (the paper's bars) "
        f"undamped and with a small hinge damping c_i = {SMALL_DAMPING:g}, and undamped the "
        "uniform rod (each bar's rotary inertia m l^2/12 about its centre, dashed squares), with "
        "their limits N -> infinity (Richardson in 1/N, dotted) and the rates of convergence, "
        f"beside Beck's {BECK} (dashed); markers: the Hopf type of the damped column at its "
        "flutter load (super- or subcritical, x where the analysis cannot be trusted)."
    )
    return base.Rendered(15, FIGURE.title, caption, [png], [csv], numbers)


FIGURE = base.Figure(
    15,
    "continuum",
    "the continuum limit: Beck's column (beyond the paper)",
    _tasks,
    _render,
)


__all__ = [
    "BARS",
    "BECK",
    "FIGURE",
    "QUICK_BARS",
    "SERIES",
    "convergence_rate",
    "flutter_point",
    "richardson",
    "uniform_column",
]
