"""The documentation's computed tables and sentences, rendered from runs: the default loads
(docs/physics.md), the co-simulation table and the energy ledger (docs/cosimulation.md), the Beck
limits (docs/reproducing-the-paper.md). tests/scenarios/test_doc_tables.py checks that each page
holds its block exactly as rendered here."""

from __future__ import annotations

import re

from ..analysis.stability import critical_loads
from ..physics.parameters import default_parameters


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
    """``format(x, spec)`` as the pages print numbers: with a typographic minus."""
    return format(x, spec).replace("-", "−")


def _percent_range(ratios) -> str:
    """[0.9949, 0.9993] -> '0.07–0.5 %' (the deviations from 1, one significant digit)."""
    lo, hi = sorted(abs(1 - r) * 100 for r in ratios)
    return f"{float(f'{lo:.1g}'):g}–{float(f'{hi:.1g}'):g} %"


#: the scenarios whose full runs the co-simulation table reports (nhfmu.scenarios.<name>.run)
SCENARIOS = ("limit_cycles", "spring_decay", "misaligned_violin", "hopf_ramp", "locomotion")


def cosim_rows(s: dict) -> str:
    """The rows of the co-simulation table (docs/cosimulation.md) for the full runs of the scenarios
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
        "([findings](reproducing-the-paper.md)) |",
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
    """The energy-ledger claim (docs/cosimulation.md), from the same full runs as ``cosim_rows``."""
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
    ]
