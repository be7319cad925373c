"""The README's computed tables and figures, rendered from runs (tests/scenarios/test_readme.py
checks that README.md holds each block exactly as rendered here)."""

from __future__ import annotations

import math
import re

from ..analysis import closed_forms as cf
from ..analysis.stability import critical_loads
from ..physics.parameters import default_parameters, from_dimensionless

#: the headline groups xi^ = [d~, M~_L, I~_rL, k~_1]
XI = (0.5, 15.0, 15.0, 50.0)


def _fmt(x, digits: int = 7) -> str:
    return "—" if x is None else f"{x:.{digits}g}"


def default_loads_table(Ns=range(1, 7)) -> str:
    """The default dead load of N bars against the column's critical loads."""
    rows = [
        "| N | c_i, c_e | flutter load | divergence load | default F | F / flutter load |",
        "|---|---|---|---|---|---|",
    ]
    for N in Ns:
        params = default_parameters(N)
        loads = critical_loads(params)
        ratio = "—" if loads.flutter is None else f"{params.F / loads.flutter:.4f}"
        rows.append(
            f"| {N} | {params.ci:g}, {params.ce:g} | {_fmt(loads.flutter)} "
            f"| {_fmt(loads.divergence)} | {params.F:.8g} | {ratio} |"
        )
    return "\n".join(rows) + "\n"


def _sci(x: float, digits: int = 2) -> str:
    """1.39998e-06 -> '1.4e-6' (``digits`` significant digits)."""
    return re.sub(
        r"e([+-])0*(\d)",
        lambda m: "e" + m.group(1).replace("+", "") + m.group(2),
        f"{x:.{digits - 1}e}",
    )


def _num(x: float, spec: str) -> str:
    """``format(x, spec)`` as the README prints numbers: with a typographic minus."""
    return format(x, spec).replace("-", "−")


def _percent_range(ratios) -> str:
    """[0.9949, 0.9993] -> '0.07–0.5 %' (the deviations from 1, one significant digit)."""
    lo, hi = sorted(abs(1 - r) * 100 for r in ratios)
    return f"{float(f'{lo:.1g}'):g}–{float(f'{hi:.1g}'):g} %"


#: the scenarios whose full runs the co-simulation table reports (nhfmu.scenarios.<name>.run)
SCENARIOS = ("limit_cycles", "spring_decay", "misaligned_violin", "hopf_ramp", "locomotion")


def cosim_rows(s: dict) -> str:
    """The rows of the README's co-simulation table for the full runs of the scenarios
    ``s = {"limit_cycles": ..., "spring_decay": ..., "misaligned_violin": ..., "hopf_ramp": ...,
    "locomotion": ...}`` (their ``run(..., short=False)`` summaries)."""
    lc, sd, mv, hr, lo = (s[k] for k in SCENARIOS)
    sk, vi = lc["skate"], lc["violin"]
    perfect, imperfect = mv["perfect"], mv["imperfect"]
    A, B = lo["A (same column)"], lo["B (other column)"]
    tip = max(sk["tip_speed_ratio"], vi["tip_speed_ratio"])
    near = hr["near_range"]
    rows = [
        "| `cosim/limit_cycles.py` | Fig. 12 | skate and violin bow, F = 1.1 F_cr, θ(0) = 0, "
        "θ̇(0) = 0.01, 300 s: Poincaré return map on θ̇₁ = 0 closes to "
        f"{_sci(sk['return_residual'])} (skate) and {_sci(vi['return_residual'])} (violin bow) of "
        f"the orbit's size; mean block velocity {sk['mean_velocity']:.4g} m/s and "
        f"{vi['mean_velocity']:.4g} m/s, constant to {_sci(sk['mean_velocity_spread'], 1)} and "
        f"{_sci(vi['mean_velocity_spread'], 1)} over the last 5 periods; periods "
        f"{sk['period']:.4f} s and {vi['period']:.4f} s; the tip stops at the corners of its "
        f"trajectory (min/max speed {tip:.1g}). Same F_cr, different cycles: θ₂ half-amplitude "
        f"{sk['amplitudes'][1]:.2g} rad against {vi['amplitudes'][1]:.2g} rad |",
        "| `cosim/spring_decay.py` | Fig. 11 | N = 3, ξ̄ = [1/2, 1, 0, 10], K̃ = 40, Δ̃ = 0.2, "
        f"c̃ᵢ = 0.2, θᵢ(0) = 1e-7: the rotations grow {_sci(sd['growth'], 1)} times, the block "
        f"moves and the spring force K(Δ − X) falls from {sd['initial_spring_force']:g} N below "
        f"the flutter load {sd['flutter_load']:.4g} N at t = {sd['time_spring_below_flutter']:.1f}"
        f" s and ends at {sd['final_spring_force']:.3g} N; the motion decays to "
        f"{_sci(sd['decay'], 1)} of its peak |",
        "| `cosim/misaligned_violin.py` | Fig. 14 | β₀ = π/100, F = 80 N: the library's "
        f"non-trivial equilibrium ({_num(mv['equilibrium'][0], '.6f')}, "
        f"{_num(mv['equilibrium'][1], '.6f')}) "
        f"matches the paper to {_sci(mv['equilibrium_error'], 1)}, its flutter load "
        f"{mv['flutter_load']:.3f} N "
        "(paper 78.276); the perfect system's cycle closes (return map "
        f"{_sci(perfect['return_residual'], 1)}) and is symmetric, the imperfect one is smaller "
        f"(θ₂: {imperfect['amplitudes'][1]:.2f} against {perfect['amplitudes'][1]:.2f} rad), "
        f"centred at θ₂ = {imperfect['centers'][1]:.2f} and asymmetric. `--long` runs 1500 s "
        "(see below) |",
        "| `cosim/hopf_ramp.py` | Sec. 6, Hopf | one co-simulation ramps the tunable `F` from "
        "0.99 F_cr to 1.1 F_cr at 0.01 N/s (set between steps): the amplitude of θ₁ grows as "
        f"(F − F_cr)^{hr['exponent']:.3f} and agrees with the library's normal form "
        f"(`nhfmu.analysis.hopf`, l₁ = {_num(hr['lyapunov'], '.5g')}) to "
        f"{_percent_range(hr['amplitude_over_prediction_near'])} for F − F_cr = "
        f"{near[0]:.1f}–{near[1]:.1f} N |",
        "| `cosim/locomotion.py` | Sec. 7, Eq. (96) | the free column coupled to two "
        "`NonholonomicDriven_N2` FMUs in one fmpy master loop (below): the driven columns' X "
        f"equals the free column's to {_sci(max(A['X_error'], B['X_error']))} m over "
        f"{lo['stop']:g} s, a copy (A) and a column with other masses, stiffnesses, damping and a "
        f"dead load of {_num(B['F'], 'g')} N opposing the motion (B); same mean velocity; the "
        "reaction differs (B) or coincides (A, whose actuator torques vanish to "
        f"{_sci(A['torque_max'], 1)} N m); B's actuators supply {B['actuator_work']:.0f} J |",
    ]
    return "\n".join(rows) + "\n"


def ledger_sentence(s: dict) -> str:
    """The README's energy-ledger claim, from the same full runs as ``cosim_rows``."""
    lc, sd, mv, hr, lo = (s[k] for k in SCENARIOS)
    free = [
        (lc["skate"]["ledger_closure"], "skate cycle"),
        (lc["violin"]["ledger_closure"], "violin bow cycle"),
        (sd["ledger_closure"], "spring"),
        (mv["perfect"]["ledger_closure"], "perfect violin bow, β₀ = 0"),
        (mv["imperfect"]["ledger_closure"], "β₀ = π/100"),
        (hr["ledger_closure"], "ramp"),
    ]
    driven = [lo["A (same column)"]["ledger_closure"], lo["B (other column)"]["ledger_closure"]]
    return (
        "Every script also plots the **energy ledger** E_kin, E_pot, E_diss, W_in and checks that\n"
        "E_kin + E_pot + E_diss − W_in stays constant, relative to the largest term: for the free "
        "column to "
        + ", ".join(f"{_sci(v)} ({what})" for v, what in free)
        + " (with the work of the load change −∫X dF where F is ramped); for the driven columns "
        f"to {_sci(driven[0])} (A) and {_sci(driven[1])} (B) (their W_in is the actuators' work)."
    )


def _maximizer(f, bounds) -> float:
    from scipy.optimize import minimize_scalar

    return minimize_scalar(
        lambda x: -f(x), bounds=bounds, method="bounded", options={"xatol": 1e-10}
    ).x


def _l1_sign_change(source: str, bracket) -> float:
    """The value of one damping source alone (skate, xi^) where l1 changes sign."""
    from scipy.optimize import brentq

    from ..analysis.hopf import hopf_point

    def l1(value):
        c = [0.0, 0.0, 0.0, 0.0]
        c[("ctL", "crL", "ci", "ce").index(source)] = value
        return hopf_point(from_dimensionless(XI, c), float(cf.flutter_load(XI, c))).lyapunov

    return brentq(l1, *bracket, xtol=1e-6)


def reproduction_table() -> str:
    """The README's table of the paper's numbers against the library's (headline xi^)."""
    from ..analysis.equilibria import equilibrium
    from ..analysis.hopf import hopf_point

    P0, D0 = cf.undamped_loads(XI)
    damped = critical_loads(default_parameters())
    half = math.pi / 2
    limits = [cf.ziegler_limit(*phi, XI) for phi in ((half, half, 0), (half, half, half))]
    limits += [cf.ziegler_limit(*phi, XI) for phi in ((0, 0, 0), (half, 0, 0))]
    phi3 = _maximizer(lambda f: cf.ziegler_limit(half, half, f, XI), (0.5, 1.4))
    phi1 = _maximizer(lambda f: cf.ziegler_limit(f, 0, 0, XI), (0.3, 1.2))
    skate, violin = (hopf_point(default_parameters(constraint=c)) for c in ("skate", "violin"))
    lam = skate.eigenvalues
    pair = lam[lam.real < -1e-6]
    pair = pair[pair.imag > 0][0]
    misaligned = default_parameters(constraint="violin", beta0=math.pi / 100, F=80.0)
    theta = equilibrium(misaligned).q[:2]
    rows = [
        ("P0, D0 (undamped)", "76.2073, 95.4109", f"{P0:.6f}, {D0:.6f}"),
        (
            "flutter, divergence with c̃_i = 1.5",
            "76.338, 108.916",
            f"{damped.flutter:.6f}, {damped.divergence:.6f}",
        ),
        (
            "single damping limits c̃_i, c̃_e, c̃_tL, c̃_rL → 0",
            "76.1388, 40.9964, 51.9875, 51.3927",
            ", ".join(f"{v:.6f}" for v in limits),
        ),
        ("c̃_e → ∞", "46.4", f"{float(cf.flutter_load(XI, [0, 0, 0, 1e7])):.4f}"),
        ("φ₃ recovering P0 (c_i–c_e)", "0.995 (text), 0.944919 (SM closed form)", f"{phi3:.6f}"),
        ("φ₁ recovering P0 (c_tL–c_rL)", "0.771", f"{phi1:.6f}"),
        (
            "eigenvalues at F_cr",
            "±1.01923i, −0.625886 ± 0.653007i",
            f"±{skate.omega:.6f}i, {_num(pair.real, '.6f')} ± {pair.imag:.6f}i",
        ),
        (
            "crossing speed dRe λ/dF",
            "0.0744935",
            f"{skate.crossing_speed:.7f} (two independent ways)",
        ),
        (
            "l₁ skate / violin",
            "−2.1838 / −0.900238",
            f"{_num(skate.lyapunov, '.4f')} / {_num(violin.lyapunov, '.4f')} (measured by "
            "simulation to 3e-4)",
        ),
        (
            "l₁ sign change with c̃_i / c̃_e alone (skate)",
            "22.07 / 482.14",
            f"{_l1_sign_change('ci', (15, 30)):.3f} / {_l1_sign_change('ce', (300, 700)):.2f}",
        ),
        (
            "violin β0 = π/100, F = 80: θ^QS",
            "−0.050282, 0.701512",
            f"{_num(theta[0], '.6f')}, {_num(theta[1], '.6f')}",
        ),
        ("its flutter load", "≈ 78.276", f"{critical_loads(misaligned).flutter_control:.3f}"),
    ]
    lines = ["| quantity | paper | nhfmu |", "|---|---|---|"]
    lines += [f"| {q} | {paper} | {ours} |" for q, paper, ours in rows]
    return "\n".join(lines) + "\n"


def beck_limits(Ns=(20, 40)) -> tuple[float, float]:
    """Richardson extrapolation (error ~ 1/N) of the flutter load of a long uniform skate column
    (k_i l_i = EI = 1, no tip device, beta0 = 0) from N = 20 and 40: undamped, and for a
    vanishing hinge damping (c_i = 1e-3)."""

    def load(N, ci):
        params = default_parameters(N).replace(k=[float(N)] * N, ML=0.0, IrL=0.0, ci=ci, ce=0.0)
        return critical_loads(params, divergence=False).flutter

    n1, n2 = Ns
    return tuple(2 * load(n2, ci) - load(n1, ci) for ci in (0.0, 1e-3))


def beck_sentence() -> str:
    undamped, vanishing = beck_limits()
    return (
        "A long uniform skate column (k_i l_i = 1, no tip device) tends to Beck's column: "
        f"Richardson extrapolation from N = 20, 40 gives {undamped:.3f} undamped (Beck: 20.05) "
        f"and {vanishing:.3f} for vanishing hinge damping (the known 10.94)."
    )


__all__ = [
    "SCENARIOS",
    "beck_limits",
    "beck_sentence",
    "cosim_rows",
    "default_loads_table",
    "ledger_sentence",
    "reproduction_table",
]
