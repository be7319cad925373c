"""Fig. 7: non-unique equilibria of a column of N = 7 bars with a skate, loaded by a spring, the
block held at X = 0: K L Delta / k = 0.1 with beta0 = pi/4 (the paper's upper part) and 1.5 with
beta0 = pi/2 (lower part).

Every equilibrium whose hinges each turn by at most half a turn (the unwound configurations the
paper draws; the skate's equilibria beyond are infinitely many) is found by
``analysis.equilibrium_set`` (shooting from the tip, see there) and drawn, with its reaction and
stability. The paper fixes
only the geometry and the load; the stability is that of equal stiffnesses, the library's N = 7
masses (m_i = 1/7 kg at mid-bar, M_L = 15 kg, I_rL = 15 kg m^2), the headline hinge damping
c_i = 1.5 and K = 100 N/m.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._text import counted
from ..analysis.equilibrium_set import equilibria
from ..physics.model import hinge_matrix
from ..physics.parameters import Parameters, default_parameters
from . import base, draw

#: the largest hinge rotation |theta_i - theta_{i-1}| of the equilibria drawn
MAX_HINGE_ROTATION = math.pi
#: the paper's two cases: (name, K L Delta / k, beta0, its label)
CASES = (
    ("upper", 0.1, math.pi / 4, r"$KL\Delta/k = 0.1$, $\beta_0 = \pi/4$"),
    ("lower", 1.5, math.pi / 2, r"$KL\Delta/k = 1.5$, $\beta_0 = \pi/2$"),
)


def case(load: float) -> Parameters:
    """N = 7 uniform bars (L = 1 m), k_i = 1 N m/rad, skate, spring: Delta = load k / (K L)."""
    # the headline hinge damping, as stated above (the defaults of N >= 3 damp the bars instead)
    params = default_parameters(7).replace(k=[1.0] * 7, loading="spring", ci=1.5, ce=0.0)
    return params.replace(Delta=load * params.reference_stiffness / (params.K * params.length))


def solve(load: float, beta0: float) -> dict:
    """Every equilibrium of one case."""
    params = case(load)
    found = equilibria(params, 0.0, beta0, max_hinge_rotation=MAX_HINGE_ROTATION)
    return {"params": params, "beta0": beta0, "equilibria": found}


def tasks(settings: base.Settings) -> list[base.Task]:
    """One task per case."""
    return [
        base.Task(f"fig7:{name}", solve, (load, beta0), cost=0.3) for name, load, beta0, _ in CASES
    ]


def render(results: dict, settings: base.Settings, out: Path) -> base.Rendered:
    """Every equilibrium drawn, case by case, sorted by elastic energy."""
    columns = 7
    solved = [(results[f"fig7:{name}"], label) for name, _, _, label in CASES]
    heights = [math.ceil(len(r["equilibria"]) / columns) for r, _ in solved]
    fig = base.blank(figsize=(17, 2.0 * sum(heights) + 0.8))
    parts = fig.subfigures(len(solved), 1, height_ratios=heights, hspace=0.04)
    rows, numbers = [], []
    for part, (r, label), height, (name, load, beta0, _) in zip(
        parts, solved, heights, CASES, strict=True
    ):
        params, found = r["params"], r["equilibria"]
        stable = sum(bool(e.stable) for e in found)
        part.suptitle(
            f"{label}: {counted(len(found), 'equilibrium', 'equilibria')} with every hinge "
            f"turned by at most half a turn ({stable} stable), sorted by elastic energy "
            "(thick: the two of least energy)",
            fontsize=10,
        )
        axes = part.subplots(height, columns, squeeze=False)
        for k, ax in enumerate(axes.flat):
            if k >= len(found):
                ax.set_visible(False)
                continue
            e = found[k]
            color = "tab:blue" if e.stable else "tab:red"
            draw.draw_column(ax, params, e.q, beta0=beta0, color=color, lw=3.0 if k < 2 else 1.8)
            ax.axhline(0.0, color="0.6", lw=0.6, zorder=1)
            ax.set_aspect("equal")
            ax.set_xlim(-0.75, 1.25)
            ax.set_ylim(-1.05, 1.05)
            ax.set_xticks([])
            ax.set_yticks([])
            state = "stable" if e.stable else "unstable"
            ax.set_title(f"#{k + 1}: p = {e.p:.4g} N, {state}", fontsize=8, color=color)
        for k, e in enumerate(found, 1):
            growth = float(np.max(e.eigenvalues.real)) if e.eigenvalues is not None else math.nan
            energy = 0.5 * float(e.theta @ hinge_matrix(params.k) @ e.theta)
            rows.append([name, load, beta0, k, *e.theta, e.X, e.p, e.stable, growth, energy])
        numbers += [
            base.Number(
                f"{name} case: equilibria found (hinges <= half a turn)",
                len(found),
                note="the paper shows a pair of them",
            ),
            base.Number(f"{name} case: stable ones", stable),
        ]
        for k in (0, 1):
            e = found[k]
            numbers.append(
                base.Number(
                    f"{name} case #{k + 1}: theta_1, theta_7 [rad]; reaction p [N]",
                    f"{e.theta[0]:.4f}, {e.theta[-1]:.4f}; {e.p:.5f}",
                )
            )
    fig.suptitle(
        "Fig. 7 — non-unique equilibria of a column of N = 7 bars with a skate, spring loading, "
        "the block held at X = 0 (blue: stable, red: unstable)",
        fontsize=11,
    )
    stem = out / "fig07_nonunique_equilibria_N7"
    png = base.save(fig, stem.with_suffix(".png"))
    header = ["case", "KLDelta_over_k", "beta0", "index"]
    header += [f"theta{i}" for i in range(1, 8)]
    header += ["X", "reaction", "stable", "max_re_eigenvalue", "elastic_energy"]
    csv = base.write_table(stem.with_suffix(".csv"), header, rows)
    caption = (
        "Non-unique equilibria of a column of N = 7 equal bars (k_i = k) with a skate, loaded "
        "through a spring with the block held at X = 0: K L Delta / k = 0.1, beta0 = pi/4 (top) "
        "and 1.5, beta0 = pi/2 (bottom; its equilibria come in mirror pairs (theta, p) -> "
        "(-theta, -p)). Every equilibrium with all hinges turned by at most half a turn, found "
        "by shooting from the tip (nhfmu equilibria --max-hinge-rotation pi; wound further, the "
        "skate's equilibria are infinitely many), drawn blue when stable and red when "
        "unstable (library defaults for the masses, hinge damping c_i = 1.5), the two of least "
        "elastic energy thick (the paper shows a pair for each case, without saying which)."
    )
    return base.Rendered(7, "non-unique equilibria, N = 7", caption, [png], [csv], numbers)


FIGURE = base.Figure(7, "equilibria", "non-unique equilibria of a 7-bar column", tasks, render)


__all__ = ["CASES", "FIGURE", "MAX_HINGE_ROTATION", "case", "solve"]
