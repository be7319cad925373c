"""One call that evaluates a case: equilibrium, spectrum, critical loads and the Hopf point.

``analyze(params)`` is pure (parameters in, a JSON-ready dict out), so sweeps can map it over a
dask cluster or a process pool. ``progress=True`` writes a line per stage on stderr and, while a
search runs, one every HEARTBEAT_SECONDS with the load it has reached (``nhfmu analyze``: from the
start for N >= PROGRESS_N, otherwise once QUIET_SECONDS have passed).
"""

from __future__ import annotations

import math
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

#: from this N on ``nhfmu analyze`` reports its stages on stderr from the start (N = 100: about
#: a second); for smaller N only once the analysis has run QUIET_SECONDS
PROGRESS_N = 100
QUIET_SECONDS = 3.0
#: while a search runs, a line on stderr at most this often (its load and evaluations so far)
HEARTBEAT_SECONDS = 2.0


def _clean(x):
    return None if x is None else float(x)


class _Stages:
    """Progress on stderr (with ``show``): a line as each stage of ``analyze`` ends, and while a
    search runs a line every HEARTBEAT_SECONDS with the load it has reached, so that a long search
    can be told from a hang; nothing before ``quiet`` seconds. The clock only decides what is
    printed, never what is computed."""

    def __init__(self, params: Parameters, show: bool, quiet: float = 0.0):
        self.show, self.quiet, self.start = show, quiet, time.perf_counter()
        self.header = f"analyzing N = {params.N}, {params.constraint}, {params.loading} loading"
        if params.beta0 != 0.0:
            self.header += f", beta0 = {params.beta0:g}"
        self.last = -math.inf
        if show and quiet <= 0.0:
            self._print()

    def _print(self, text: str | None = None) -> None:
        """The case's line first (once), then ``text``."""
        lines = [self.header] if self.header else []
        self.header = ""
        elapsed = time.perf_counter() - self.start
        for line in lines + ([] if text is None else [text]):
            print(f"[{elapsed:7.1f} s] {line}", file=sys.stderr, flush=True)
        self.last = elapsed

    def say(self, text: str) -> None:
        if self.show and time.perf_counter() - self.start >= self.quiet:
            self._print(text)

    def searching(self, name: str, value: float, evaluations: int) -> None:
        """``critical_loads``' progress: called at every evaluation, printed now and then."""
        if not self.show:
            return
        elapsed = time.perf_counter() - self.start
        if elapsed >= self.quiet and elapsed - self.last >= HEARTBEAT_SECONDS:
            self._print(
                f"searching the critical loads: {name} = {value:.6g}, {evaluations} evaluations"
            )


#: at the fold an eigenvalue below this fraction of the median modulus counts as the zero one
FOLD_ZERO_RTOL = 1e-3


def _fold_spectrum(lam) -> dict[str, Any] | None:
    """The eigenvalues at the fold: the largest real part, the smallest modulus, and whether one
    is at zero (the fold is a loss of stability) or none (only the branch at X = 0 ends)."""
    if lam is None:
        return None
    lam = np.asarray(lam)
    modulus = np.abs(lam)
    return {
        "max_real": float(np.max(lam.real)),
        "min_modulus": float(np.min(modulus)),
        "zero_eigenvalue": bool(np.min(modulus) < FOLD_ZERO_RTOL * max(1.0, np.median(modulus))),
    }


@single_blas_thread
def analyze(
    params: Parameters, progress: bool = False, quiet_seconds: float = 0.0
) -> dict[str, Any]:
    """The stability summary of a case (docs/command-line.md gives the meaning of each field);
    ``progress``: progress lines on stderr (``_Stages``), none before ``quiet_seconds``."""
    stages = _Stages(params, progress, quiet_seconds)
    loads = critical_loads(params, progress=stages.searching)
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
        "buckling_spectrum": _fold_spectrum(loads.buckling_eigenvalues),
        "search": {
            "instabilities_searched_to": _clean(loads.searched_to),
            "buckling_searched_to": _clean(loads.buckling_searched_to),
            "evaluations": loads.evaluations,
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

    ctrl, search = result["critical_control"], result["search"]
    name = ctrl["name"]
    unit = _UNITS[name]
    searched = search["instabilities_searched_to"]
    below = f" below {name} = {searched:.6g} {unit}" if searched is not None else ""

    def critical(kind: str) -> str:
        """p_cr in N with the load that produces it, or 'none found' (below the range searched)."""
        p, control = result[f"{kind}_load"], ctrl[kind]
        if p is None:
            return fmt(p) + below
        at = f"   (at {name} = {fmt(control)} {unit})" if control is not None else ""
        return f"{fmt(p)} N{at}"

    lines = [
        f"Column: N = {result['N']}, {result['constraint']} constraint, "
        f"{result['loading']} loading",
        f"  flutter load    p_cr = {critical('flutter')}",
        f"  divergence load p_cr = {critical('divergence')}",
    ]
    if result["buckling_load"] is not None:
        lines.append(f"  buckling (fold of the equilibria) p_cr = {critical('buckling')}")
        at = result["buckling_spectrum"]
        verdict = (
            "an eigenvalue at zero: the equilibria lose stability there"
            if at["zero_eigenvalue"]
            else "no eigenvalue at zero: the branch at X = 0 ends there, not its stability"
        )
        lines.append(
            f"    at the fold max Re(lambda) = {at['max_real']:.3g} 1/s, "
            f"min |lambda| = {at['min_modulus']:.3g} 1/s ({verdict})"
        )
    elif search["buckling_searched_to"] is not None:
        lines.append(
            f"  buckling: no fold of the equilibria below {name} = "
            f"{search['buckling_searched_to']:.6g} {unit} (the range searched)"
        )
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
