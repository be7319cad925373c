"""One call that evaluates a case: equilibrium, spectrum, critical loads and the Hopf point.

``analyze(params)`` is pure (parameters in, a JSON-ready dict out), so sweeps can map it over a
dask cluster or a process pool. ``progress=True`` writes a line per stage on stderr (long chains:
``nhfmu analyze`` does so from N = PROGRESS_N on).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from ..errors import EquilibriumError
from ..physics.parameters import Parameters, dimensionless
from ._blas import single_blas_thread
from .equilibria import equilibrium
from .hopf import hopf_point
from .stability import critical_loads, linear_model, straight_spectrum

#: from this N on ``nhfmu analyze`` reports its stages on stderr (N = 100: about a second)
PROGRESS_N = 100


def _clean(x):
    return None if x is None else float(x)


class _Stages:
    """A line on stderr as each stage of ``analyze`` ends (with ``show``), with its time."""

    def __init__(self, params: Parameters, show: bool):
        self.show, self.start = show, time.perf_counter()
        self.say(f"analyzing N = {params.N}, {params.constraint}, {params.loading} loading")

    def say(self, text: str) -> None:
        if self.show:
            print(
                f"[{time.perf_counter() - self.start:7.1f} s] {text}", file=sys.stderr, flush=True
            )


@single_blas_thread
def analyze(params: Parameters, progress: bool = False) -> dict[str, Any]:
    """The stability summary of a case (docs/command-line.md gives the meaning of each field);
    ``progress``: a line per stage on stderr."""
    stages = _Stages(params, progress)
    loads = critical_loads(params)
    stages.say(f"critical loads: flutter {loads.flutter}, divergence {loads.divergence}")
    control = "F" if params.loading == "dead" else "Delta"
    result: dict[str, Any] = {
        "N": params.N,
        "constraint": params.constraint,
        "loading": params.loading,
        "flutter_load": _clean(loads.flutter),
        "divergence_load": _clean(loads.divergence),
        "buckling_load": _clean(loads.buckling),
        "critical_control": {
            "name": control,
            "flutter": _clean(loads.flutter_control),
            "divergence": _clean(loads.divergence_control),
            "buckling": _clean(loads.buckling_control),
        },
    }
    try:
        eq = equilibrium(params)
    except EquilibriumError as exc:
        result.update(equilibrium=None, reaction=None, eigenvalues=None, stable=None, note=str(exc))
    else:
        straight = params.beta0 == 0.0 and params.loading == "dead"
        lam = straight_spectrum(params) if straight else linear_model(params, eq).eigenvalues()
        scale = max(1.0, float(np.max(np.abs(lam))))
        result.update(
            equilibrium=[float(v) for v in eq.q],
            reaction=float(eq.p),
            eigenvalues=[[float(z.real), float(z.imag)] for z in lam],
            stable=bool(np.max(lam.real) <= 1e-10 * scale),
        )
        stages.say(f"the {len(lam)} eigenvalues at the case's load")
    hopf = hopf_point(params, loads.flutter_control) if loads.flutter is not None else None
    if hopf is not None:
        stages.say(f"Hopf point: {hopf.kind}")
    result["hopf"] = (
        None
        if hopf is None
        else {
            "F": hopf.F,
            "omega": hopf.omega,
            "crossing_speed": hopf.crossing_speed,
            "lyapunov": hopf.lyapunov,
            "type": hopf.kind,
            "trusted": hopf.trusted,
            "caveat": hopf.caveat or None,
            "condition": hopf.condition,
            "eigenvalues": [[float(z.real), float(z.imag)] for z in hopf.eigenvalues],
        }
    )
    groups = dimensionless(params)
    result["dimensionless"] = {
        "xi": list(groups["xi"]),
        "c": list(groups["c"]),
        "p": groups["p"],
        "T": groups["T"],
    }
    result["parameters"] = params.flat()
    return result


#: the unit of each load parameter a summary names
_UNITS = {"F": "N", "Delta": "m"}

#: what the summary's terms mean, for a reader who has not read the paper (``explain=True``)
GLOSSARY = {
    "p": "p_cr is the compressive reaction p of the end constraint at the critical point, given "
    "with the load that produces it",
    "p=F": "; on the straight column a dead load is carried whole, so p = F and the two numbers "
    "are one",
    "hopf": "At the Hopf point a complex pair of eigenvalues crosses the imaginary axis: omega0 "
    "is the frequency of the flutter that starts there, dRe(lambda)/dF how fast the pair's growth "
    "rate Re(lambda) rises through zero as the load grows, l1 (the first Lyapunov coefficient, "
    "the cubic term of the normal form) what follows: l1 < 0, supercritical, a stable limit cycle "
    "that grows from zero amplitude past the point; l1 > 0, subcritical, a jump to a large "
    "motion",
}


def summary_text(result: dict[str, Any], explain: bool = False) -> str:
    """A readable report of ``analyze``'s result; ``explain``: with a few words on what each
    term means (GLOSSARY), as ``nhfmu demo`` prints it."""

    def fmt(x, digits=6):
        return "none found" if x is None else f"{x:.{digits}f}"

    ctrl = result["critical_control"]
    unit = _UNITS[ctrl["name"]]

    def critical(kind: str) -> str:
        """p_cr in N with the load that produces it, or 'none found'."""
        p, control = result[f"{kind}_load"], ctrl[kind]
        if p is None:
            return fmt(p)
        at = f"   (at {ctrl['name']} = {fmt(control)} {unit})" if control is not None else ""
        return f"{fmt(p)} N{at}"

    lines = [
        f"Column: N = {result['N']}, {result['constraint']} constraint, "
        f"{result['loading']} loading",
        f"  flutter load    p_cr = {critical('flutter')}",
        f"  divergence load p_cr = {critical('divergence')}",
    ]
    if result["buckling_load"] is not None:
        lines.append(f"  buckling (fold of the equilibria) p_cr = {critical('buckling')}")
    if explain:
        carried_whole = result["loading"] == "dead" and result["parameters"]["beta0"] == 0.0
        lines.append(_note(GLOSSARY["p"] + (GLOSSARY["p=F"] if carried_whole else "") + "."))
    if result["equilibrium"] is None:
        lines.append(f"  equilibrium: {result.get('note')}")
    else:
        eq = ", ".join(f"{v:.6g}" for v in result["equilibrium"])
        reaction = result["reaction"] + 0.0  # + 0.0: no "-0"
        lines.append(f"  equilibrium q = [{eq}], reaction p = {reaction:.6g} N")
        eig = ", ".join(f"{re:.6g}{im:+.6g}i" for re, im in result["eigenvalues"])
        case_load = result["parameters"][ctrl["name"]]
        lines.append(f"  eigenvalues at the case's {ctrl['name']} = {case_load:g} {unit}: {eig}")
        lines.append(
            "  straight/equilibrium configuration is "
            f"{'STABLE' if result['stable'] else 'UNSTABLE'}"
        )
    hopf = result["hopf"]
    if hopf is None:
        lines.append(
            "  Hopf point: not applicable "
            "(no flutter, no damping, or not a dead load on a cyclic X)"
        )
    elif hopf["trusted"]:
        lines.append(
            f"  Hopf point at F = {hopf['F']:.6f} N: omega0 = {hopf['omega']:.6f} rad/s, "
            f"dRe(lambda)/dF = {hopf['crossing_speed']:.6g} 1/(N s), "
            f"l1 = {hopf['lyapunov']:.6g} ({hopf['type']})"
        )
    else:
        lines.append(
            f"  Hopf point at F = {hopf['F']:.6f} N: omega0 = {hopf['omega']:.6f} rad/s; "
            f"the crossing speed ({hopf['crossing_speed']:.3g}) and l1 ({hopf['lyapunov']:.3g}) "
            f"cannot be trusted, so no sub- or supercritical verdict: {hopf['caveat']}"
        )
    if explain and hopf is not None:
        lines.append(_note(GLOSSARY["hopf"] + "."))
    return "\n".join(lines)


def _note(text: str) -> str:
    """An explanation under the numbers: indented, wrapped, in parentheses."""
    import textwrap

    return textwrap.fill(f"({text})", width=98, initial_indent="    ", subsequent_indent="     ")


__all__ = ["GLOSSARY", "PROGRESS_N", "analyze", "summary_text"]
