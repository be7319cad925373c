"""The page ``documentation/index.html`` inside every FMU of the project (FMI's place for it: tools
show it beside the model).

One self-contained HTML page (inline CSS and SVG, no external asset) per FMU, written at build
time: what the model is, its equations in brief, the table of every variable (from the FMU's
variable list, the one its modelDescription is written from: ``nhfmu.fmu.variables`` over
``PARAMETER_SPECS``), the stability summary at the FMU's default parameters
(``nhfmu.analysis.summary.analyze``; for the controller its design and poles), one figure, how to
build it and what it needs at run time, and the paper's citation.

The page is FMI-version agnostic: ``column_page``, ``driven_page`` and ``controller_page`` take
the FMI version, the FMU's variables and the words on how it is built and run, and return the
page's bytes, which a build stores as ``DOCUMENTATION`` in the archive. The analysis runs here,
at build time; nothing of it enters the FMU's run time.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from html import escape

import numpy as np

from ..physics.parameters import Parameters, default_parameters
from .model_description import TIME_DESCRIPTION, declared_range, fmt_value
from .variables import FmuVariable

#: where FMI puts the documentation in the archive
DOCUMENTATION = "documentation/index.html"
#: the paper as the README cites it
PAPER = {
    "authors": "Alessandro Cazzolli, Francesco Dal Corso, Davide Bigoni",
    "title": (
        "Non-holonomic constraints inducing flutter instability in structures under "
        "conservative loadings"
    ),
    "journal": "Journal of the Mechanics and Physics of Solids",
    "volume": "138",
    "article": "103919",
    "year": "2020",
    "doi": "10.1016/j.jmps.2020.103919",
}
#: FMI 3.0's names of the FMI 2.0 types the variable lists use
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32"}

COLUMN_EQUATIONS = (
    "q = [θ<sub>1</sub> … θ<sub>N</sub>, X]: the bar rotations and the sliding block.",
    "T = ½ q̇ᵀ M(q) q̇ (point masses m<sub>i</sub> at d<sub>i</sub>, the tip device M<sub>L</sub>,"
    " I<sub>rL</sub>, the block M<sub>X</sub>); V = Ξ(X) + ½ k<sub>1</sub> θ<sub>1</sub>² +"
    " ½ Σ k<sub>i</sub> (θ<sub>i</sub> − θ<sub>i−1</sub>)², Ξ = −F X (dead load) or"
    " ½ K (X − Δ)² (spring); a Rayleigh function of c<sub>e</sub>, c<sub>i</sub>,"
    " c<sub>tL</sub>, c<sub>rL</sub>.",
    "The end constraint a(q) · q̇ = 0: skate a = [l<sub>i</sub> sin(θ<sub>N</sub> + β<sub>0</sub>"
    " − θ<sub>i</sub>) …, cos(θ<sub>N</sub> + β<sub>0</sub>)]; violin bow a<sub>i</sub> ="
    " l<sub>i</sub> sin(β<sub>0</sub> − θ<sub>i</sub>) (i &lt; N), a<sub>N</sub> ="
    " (L − X) sin β<sub>0</sub> − Σ<sub>i&lt;N</sub> l<sub>i</sub> sin(β<sub>0</sub> −"
    " θ<sub>i</sub>), a<sub>X</sub> = cos β<sub>0</sub>.",
    "M q̈ + h(q, q̇) + C q̇ + ∇V + p a = Q<sub>in</sub> (the inputs F_in and torque[i]), the"
    " reaction p the multiplier; Ẋ follows from the constraint, so the state is [θ, X, θ̇] and"
    " |a · q̇| stays at rounding.",
    "Linear stability at the equilibrium: M, C, K, the geometric stiffness G = ∂a/∂q and"
    " w = a(q<sup>QS</sup>) (the paper's Eq. (32)); flutter where a complex pair of"
    " eigenvalues crosses the imaginary axis, divergence where a real one does.",
)


@dataclass(frozen=True)
class Page:
    """What one FMU's page says (HTML fragments where named so, else plain text)."""

    title: str
    fmi_version: str
    description: str  # the modelDescription's description: plain text
    about_html: str
    equations_html: Sequence[str]
    variables: Sequence[FmuVariable]
    stability_title: str
    stability_rows: Sequence[tuple[str, str, str | None]]  # (quantity, value, element id)
    figure_svg: str
    figure_caption: str
    build_html: Sequence[str]
    runtime_html: str
    notes_html: Sequence[str] = field(default_factory=tuple)


# --- the page ----------------------------------------------------------------------------------
STYLE = """
body { font-family: sans-serif; max-width: 62em; margin: 1em auto; padding: 0 1em;
  line-height: 1.4; color: #222; }
table { border-collapse: collapse; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.4em; text-align: left; vertical-align: top; }
th { background: #eee; }
td.num { text-align: right; font-family: monospace; white-space: nowrap; }
code, pre { font-family: monospace; background: #f4f4f4; }
pre { padding: 0.5em; overflow-x: auto; }
figure { margin: 1em 0; }
figcaption { font-size: 0.9em; color: #444; }
"""


def _type_name(v: FmuVariable, fmi_version: str) -> str:
    if fmi_version.startswith("3"):
        return FMI3_TYPES.get(v.type, v.type)
    return "Integer" if v.type == "Boolean" else v.type  # FMI 2.0: a flag is an Integer 0/1


def _cell(text, numeric: bool = False) -> str:
    css = ' class="num"' if numeric else ""
    return f"<td{css}>{'' if text is None else escape(str(text))}</td>"


def range_rule(v: FmuVariable) -> tuple[str | None, str | None]:
    """The min and max cells of ``v``: the modelDescription's min and max, except that an open
    bound is shown as the rule ('> 0'), not as the nearest float inside it that FMI's inclusive
    min and max must declare (2.2250738585072014e-308 for '> 0')."""
    lo, hi = declared_range(v)
    spec = v.spec
    if spec is not None and spec.kind == "real":
        if spec.min_open:
            lo = f"> {_bound(spec.minimum)}"
        if spec.max_open:
            hi = f"< {_bound(spec.maximum)}"
    return lo, hi


def _bound(x: float) -> str:
    """A bound of a rule as people write it (0, not 0.0), every digit kept (pi/2's)."""
    short = f"{x:g}"
    return short if float(short) == x else fmt_value(x)


def variable_rows(variables: Sequence[FmuVariable], fmi_version: str) -> list[str]:
    """The table's rows, one per variable the modelDescription lists, in value-reference order
    (FMI 3.0: first the independent variable ``time``, whose value reference follows every
    other)."""
    rows = []
    if fmi_version.startswith("3"):
        rows.append(
            f'<tr id="vr{len(variables)}"><td><code>time</code></td>'
            + "".join(map(_cell, ("independent", "continuous", "Float64", "s", "", "", "")))
            + _cell(TIME_DESCRIPTION)
            + "</tr>"
        )
    for vr, v in enumerate(variables):
        lo, hi = range_rule(v)
        start = None if v.start is None else fmt_value(v.start)
        rows.append(
            f'<tr id="vr{vr}">'
            + f"<td><code>{escape(v.name)}</code></td>"
            + _cell(v.causality)
            + _cell(v.variability)
            + _cell(_type_name(v, fmi_version))
            + _cell(v.unit)
            + _cell(lo, True)
            + _cell(hi, True)
            + _cell(start, True)
            + _cell(v.description)
            + "</tr>"
        )
    return rows


def variables_table(rows: Sequence[str]) -> str:
    """The table of ``variable_rows``."""
    head = ("name", "causality", "variability", "type", "unit", "min", "max", "start")
    cells = "".join(f"<th>{h}</th>" for h in head + ("description",))
    return "\n".join(
        ['<table id="variables">', f"<thead><tr>{cells}</tr></thead><tbody>", *rows]
        + ["</tbody></table>"]
    )


def render(page: Page) -> bytes:
    """The page as UTF-8 HTML5 (also well-formed XML: void elements closed, no named entity)."""
    paper = (
        f"{escape(PAPER['authors'])}, <cite>{escape(PAPER['title'])}</cite>, "
        f"<i>{escape(PAPER['journal'])}</i> {PAPER['volume']}, {PAPER['article']} "
        f"({PAPER['year']}), doi:{escape(PAPER['doi'])}."
    )
    rows = variable_rows(page.variables, page.fmi_version)
    stability = ["<table>"]
    for quantity, value, key in page.stability_rows:
        element_id = f' id="{key}"' if key else ""
        stability.append(f"<tr><th>{quantity}</th><td{element_id}>{escape(value)}</td></tr>")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en" xmlns="http://www.w3.org/1999/xhtml">',
        "<head>",
        '<meta charset="utf-8"/>',
        f"<title>{escape(page.title)}</title>",
        f"<style>{STYLE}</style>",
        "</head>",
        "<body>",
        f"<h1>{escape(page.title)}</h1>",
        f'<p id="description">{escape(page.description)}</p>',
        f"<p>FMI {escape(page.fmi_version)}. {page.about_html}</p>",
        "<h2>Equations in brief</h2>",
        "<ul>",
        *(f"<li>{line}</li>" for line in page.equations_html),
        "</ul>",
        f"<h2>{escape(page.stability_title)}</h2>",
        *stability,
        "</table>",
        "<figure>",
        page.figure_svg,
        f"<figcaption>{page.figure_caption}</figcaption>",
        "</figure>",
        f"<h2>Variables ({len(rows)})</h2>",
        variables_table(rows),
        "<h2>Building and running it</h2>",
        *(f"<p>{paragraph}</p>" for paragraph in page.build_html),
        f"<p>{page.runtime_html}</p>",
        *(f"<p>{note}</p>" for note in page.notes_html),
        "<h2>Citation</h2>",
        f'<p id="citation">{paper}</p>',
        "<p>Generated by nhfmu.fmu.documentation when the FMU was built.</p>",
        "</body>",
        "</html>",
        "",
    ]
    return "\n".join(parts).encode("utf-8")


# --- the figure: an inline SVG plot -------------------------------------------------------------
def _ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    raw = (hi - lo) / count
    power = 10.0 ** math.floor(math.log10(raw))
    step = next(m * power for m in (1, 2, 2.5, 5, 10) if m * power >= raw)
    first = math.ceil(lo / step) * step
    return [first + i * step for i in range(int((hi - first) / step + 1e-9) + 1)]


def svg_plot(
    curves: Sequence[tuple[np.ndarray, np.ndarray, str]],
    x_label: str,
    y_label: str,
    markers: Sequence[tuple[float, str]] = (),
) -> str:
    """A small line plot: ``curves`` (x, y, colour) and vertical ``markers`` (x, label); a dotted
    line at y = 0."""
    width, height, left, right, top, bottom = 640, 300, 60, 16, 30, 44
    xs = np.concatenate([c[0] for c in curves])
    ys = np.concatenate([c[1] for c in curves])
    x0, x1 = float(xs.min()), float(xs.max())
    y0, y1 = float(ys.min()), float(ys.max())
    pad = 0.05 * (y1 - y0 or 1.0)
    y0, y1 = y0 - pad, y1 + pad

    def sx(x):
        return left + (x - x0) / (x1 - x0) * (width - left - right)

    def sy(y):
        return top + (y1 - y) / (y1 - y0) * (height - top - bottom)

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" '
        f'width="{width}" height="{height}" font-size="12" font-family="sans-serif">',
        f'<rect x="{left}" y="{top}" width="{width - left - right}" '
        f'height="{height - top - bottom}" fill="none" stroke="#444"/>',
    ]
    for t in _ticks(x0, x1):
        out.append(
            f'<line x1="{sx(t):.1f}" y1="{height - bottom}" x2="{sx(t):.1f}" '
            f'y2="{height - bottom + 4}" stroke="#444"/>'
            f'<text x="{sx(t):.1f}" y="{height - bottom + 16}" text-anchor="middle">{t:g}</text>'
        )
    for t in _ticks(y0, y1):
        out.append(
            f'<line x1="{left - 4}" y1="{sy(t):.1f}" x2="{left}" y2="{sy(t):.1f}" stroke="#444"/>'
            f'<text x="{left - 6}" y="{sy(t) + 4:.1f}" text-anchor="end">{t:g}</text>'
        )
    out.append(
        f'<text x="{(left + width - right) / 2}" y="{height - 8}" '
        f'text-anchor="middle">{escape(x_label)}</text>'
        f'<text x="14" y="{(top + height - bottom) / 2}" text-anchor="middle" '
        f'transform="rotate(-90 14 {(top + height - bottom) / 2})">{escape(y_label)}</text>'
    )
    if y0 < 0.0 < y1:
        out.append(
            f'<line x1="{left}" y1="{sy(0.0):.1f}" x2="{width - right}" y2="{sy(0.0):.1f}" '
            'stroke="#999" stroke-dasharray="2 3"/>'
        )
    for row, (x, label) in enumerate(sorted(markers)):  # labels on alternate rows
        out.append(
            f'<line x1="{sx(x):.1f}" y1="{top}" x2="{sx(x):.1f}" y2="{height - bottom}" '
            f'stroke="#c33" stroke-dasharray="5 3"/>'
            f'<text x="{sx(x) + 3:.1f}" y="{top - 16 + 14 * (row % 2)}" fill="#c33">'
            f"{escape(label)}</text>"
        )
    for x, y, colour in curves:
        path = " ".join(f"{sx(a):.1f},{sy(b):.1f}" for a, b in zip(x, y, strict=True))
        out.append(f'<polyline points="{path}" fill="none" stroke="{colour}" stroke-width="1.5"/>')
    out.append("</svg>")
    return "\n".join(out)


# --- the column's stability at its defaults -----------------------------------------------------
def _complex_text(values) -> str:
    return ", ".join(
        f"{z.real:.6g}" + (f" {'+' if z.imag > 0 else '-'} {abs(z.imag):.6g}i" if z.imag else "")
        for z in values
    )


@functools.lru_cache(maxsize=8)
def _column_analysis(N: int) -> tuple[dict, str]:
    """``analyze`` at the defaults for N bars and the figure of the growth rates against the
    load (once per N and process: the native and the pythonfmu build of one N share it)."""
    from ..analysis.equilibria import with_load
    from ..analysis.stability import eigenvalues
    from ..analysis.summary import analyze

    params = default_parameters(N)
    result = analyze(params)
    loads = [result["flutter_load"], result["divergence_load"], params.F]
    # up to past the critical loads; with none (N = 1) to k_1 / L, the rigid bar's Euler load
    top = max((x for x in loads if x), default=0.0) or params.k[0] / sum(params.l)
    grid = np.linspace(0.0, 1.2 * top, 41)
    rates = np.array([np.sort(eigenvalues(with_load(params, F)).real)[::-1] for F in grid])
    colours = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf")
    curves = [(grid, rates[:, j], colours[j % len(colours)]) for j in range(rates.shape[1])]
    markers = [(params.F, "default F")] + [
        (result[f"{name}_load"], name)
        for name in ("flutter", "divergence")
        if result[f"{name}_load"] is not None
    ]
    figure = svg_plot(curves, "dead load F [N]", "Re λ [1/s]", markers)
    return result, figure


def _number(x, unit: str = "", digits: int = 6) -> str:
    return "none found" if x is None else f"{x:.{digits}f}" + (f" {unit}" if unit else "")


def column_stability_rows(params: Parameters, result: dict) -> list[tuple[str, str, str | None]]:
    """The rows of ``analyze``'s ``result`` for ``params``, with ids the tests read."""
    unit = "N" if params.loading == "dead" else ""
    rows = [
        ("flutter load p<sub>cr</sub>", _number(result["flutter_load"], unit), "flutter-load"),
        (
            "divergence load p<sub>cr</sub>",
            _number(result["divergence_load"], unit),
            "divergence-load",
        ),
    ]
    if result["buckling_load"] is not None:
        rows.append(("buckling load (fold)", _number(result["buckling_load"], unit), None))
    if result["eigenvalues"] is None:
        rows.append(("equilibrium", result.get("note") or "none found", None))
    else:
        lam = [complex(re, im) for re, im in result["eigenvalues"]]
        verdict = "stable" if result["stable"] else "unstable (flutter or divergence)"
        rows += [
            (f"eigenvalues at F = {params.F:g} N", _complex_text(lam), "eigenvalues"),
            ("the equilibrium there", verdict, "verdict"),
        ]
    hopf = result["hopf"]
    rows.append(
        (
            "Hopf point",
            "not applicable"
            if hopf is None
            else (
                f"F = {hopf['F']:.6f} N, ω0 = {hopf['omega']:.6f} rad/s, dRe λ/dF = "
                f"{hopf['crossing_speed']:.6g}, first Lyapunov coefficient l1 = "
                f"{hopf['lyapunov']:.6g}: {hopf['type']}"
            ),
            "hopf",
        )
    )
    return rows


def column_page(
    N: int,
    variables: Sequence[FmuVariable],
    description: str,
    model_identifier: str,
    fmi_version: str,
    build_html: Sequence[str],
    runtime_html: str,
    about_html: str = "Co-simulation, with FMU states (get, set, serialize).",
) -> bytes:
    """The page of a column FMU (native or pythonfmu) for N bars."""
    params = default_parameters(N)
    result, figure = _column_analysis(N)
    return render(
        Page(
            title=model_identifier,
            fmi_version=fmi_version,
            description=description,
            about_html=about_html,
            equations_html=COLUMN_EQUATIONS,
            variables=variables,
            stability_title=f"Stability at the default parameters ({_plain(params)})",
            stability_rows=column_stability_rows(params, result),
            figure_svg=figure,
            figure_caption=(
                "Growth rates Re λ of the 2N eigenvalues of the straight column against the dead"
                " load F, the other parameters at their defaults; flutter where a complex pair"
                " crosses zero, divergence where a real one does (<code>nhfmu analyze --bars "
                f"{N}</code> prints the same numbers)."
            ),
            build_html=build_html,
            runtime_html=runtime_html,
        )
    )


def _plain(params: Parameters) -> str:
    return (
        f"N = {params.N}, {params.constraint}, {params.loading} load F = {params.F:g} N, "
        f"ci = {params.ci:g}, ce = {params.ce:g}"
    )


DRIVEN_EQUATIONS = (
    "The column's equations (below for the free column) with the rotations θ(t) prescribed:"
    " the inputs θ_in, ω_in at the communication points, joined within a step by the Hermite"
    " polynomial of the last hold_samples samples.",
    "Ẋ = −(a<sub>θ</sub> · θ̇) / a<sub>X</sub> from the constraint (RK4 over substeps); the"
    " reaction p and the actuator torques from the Lagrange equations with the accelerations of"
    " the polynomial; the energy ledger by Simpson's rule.",
    *COLUMN_EQUATIONS[1:4],
)


def driven_page(
    N: int,
    variables: Sequence[FmuVariable],
    description: str,
    model_identifier: str,
    fmi_version: str,
    build_html: Sequence[str],
    runtime_html: str,
) -> bytes:
    """The page of the driven column's FMU (the paper's Sec. 7: locomotion by imposed
    rotations)."""
    params = default_parameters(N)
    result, figure = _column_analysis(N)
    return render(
        Page(
            title=model_identifier,
            fmi_version=fmi_version,
            description=description,
            about_html=(
                "Co-simulation. The rotations are inputs: the FMU integrates the block and returns"
                " the torques that impose them (the paper's Sec. 7, limbless locomotion)."
            ),
            equations_html=DRIVEN_EQUATIONS,
            variables=variables,
            stability_title=(
                f"Stability of the free column at these parameters ({_plain(params)})"
            ),
            stability_rows=column_stability_rows(params, result),
            figure_svg=figure,
            figure_caption=(
                "Growth rates Re λ of the free column (rotations not imposed) against the dead"
                " load F, the other parameters at the FMU's defaults."
            ),
            build_html=build_html,
            runtime_html=runtime_html,
        )
    )


# --- the controller -----------------------------------------------------------------------------
def controller_page(
    design,
    variables: Sequence[FmuVariable],
    description: str,
    model_identifier: str,
    fmi_version: str,
    build_html: Sequence[str],
) -> bytes:
    """The page of the LQR controller FMU of ``design`` (an ``nhfmu.linear.control.LQRDesign``)."""
    open_poles, closed_poles = np.asarray(design.open_poles), np.asarray(design.closed_poles)
    x = ", ".join(design.states)
    u = ", ".join(design.inputs)
    rows = [
        ("design load", f"F = {design.params.F:.6g} N", "design-load"),
        ("fed back", f"x = [{x}]", None),
        ("drives", f"u = [{u}]", None),
        ("alpha (every closed-loop pole has Re &lt; −alpha)", f"{design.alpha:g}", None),
        ("open-loop poles at the design load", _complex_text(open_poles), "open-poles"),
        ("closed-loop poles there", _complex_text(closed_poles), "closed-poles"),
    ]
    figure = _controller_figure(design)
    return render(
        Page(
            title=model_identifier,
            fmi_version=fmi_version,
            description=description,
            about_html=(
                "Co-simulation, no Python at run time: a static state feedback for the"
                f" column NonholonomicColumn_N{design.params.N}, connected to it name to name"
                " (its inputs are the column's state outputs, its outputs the column's inputs)."
            ),
            equations_html=(
                "u = −K (x − x<sub>eq</sub>) for t ≥ t_on, u = 0 before (the loop open); the"
                " outputs follow the inputs at once (direct feedthrough).",
                "K minimizes ∫ (xᵀQx + uᵀRu) dt on the column linearized at the design load"
                " (A + alpha I in place of A), the LQR of python-control.",
            ),
            variables=variables,
            stability_title="Design",
            stability_rows=rows,
            figure_svg=figure,
            figure_caption=(
                "Growth rates Re λ of the closed-loop poles (this K) against the dead load F the"
                " column is run at, the rest as designed: where a curve rises above zero the gain"
                " no longer holds the column."
            ),
            build_html=build_html,
            runtime_html="It needs the C runtime only (libc, libm).",
        )
    )


def _controller_figure(design) -> str:
    """The growth rates of the loop closed by the design's K against the run load, 0 to 3 x the
    flutter load of the design's column (the open loop's are on the column FMU's page)."""
    from ..analysis.equilibria import with_load
    from ..analysis.stability import critical_loads

    flutter = critical_loads(design.params).flutter
    grid = np.linspace(0.0, 3.0 * flutter, 41)
    closed = np.array(
        [np.sort(design.poles_at(with_load(design.params, F)).real)[::-1] for F in grid]
    )
    curves = [(grid, closed[:, j], "#1f77b4") for j in range(closed.shape[1])]
    markers = [(flutter, "flutter of the open loop"), (design.params.F, "design")]
    return svg_plot(curves, "dead load F the column is run at [N]", "Re λ [1/s]", markers)


# --- the words on building and running, per kind of FMU -----------------------------------------
def native_build_html(
    model_identifier: str, sources: Sequence[str], fmi_version: str = "2.0"
) -> list[str]:
    """How to build a native FMU from its ``sources/`` (the compilation units ``sources``)."""
    prefix = f"FMI{fmi_version.split('.')[0]}_FUNCTION_PREFIX"
    return [
        "The binary under <code>binaries/</code> is compiled from <code>sources/</code>, which"
        " holds every file needed (the compilation units, listed in the modelDescription:"
        f" {escape(', '.join(sources))}). On another platform:",
        f"<code>cc -shared -fPIC -O2 -ffp-contract=off -I sources sources/*.c -o"
        f" {escape(model_identifier)}.so"
        f" -lm</code> (C99; define {prefix} to link it statically), or let the importing tool"
        " compile the sources (fmpy: <code>fmpy compile</code>).",
    ]


def native_runtime_html() -> str:
    return (
        "At run time it needs the C runtime only (libc, libm): no Python, any working folder,"
        " any environment."
    )


def pythonfmu_runtime_html(
    command: str, python: str, requirements: dict, compiled_core: bool
) -> str:
    """What a pythonfmu FMU needs at run time: the Python that built it (``command`` rebuilds
    it)."""
    needs = ", ".join(f"{escape(k)} {escape(str(v))}" for k, v in requirements.items())
    core = (
        "It steps the column's C core compiled into its resources (ctypes)."
        if compiled_core
        else "It steps the reference model (nhfmu.physics) through scipy, some hundred times slower"
        " than the compiled core (no C compiler was found when it was built)."
    )
    return (
        "At run time it needs the Python that built it, with its packages:"
        f" <code>{escape(python)}</code> ({needs}), on this platform (Linux x86-64):"
        f" its resources carry a copy of nhfmu's physics, not an interpreter. {core} On another"
        f" machine rebuild it there: <code>pip install nhfmu</code>, then"
        f" <code>{escape(command)}</code>."
    )


def pythonfmu_build_html(command: str) -> list[str]:
    """How a pythonfmu FMU is built (it has no ``sources/``: its model is a Python slave)."""
    return [
        f"Built by <code>{escape(command)}</code> (nhfmu.fmu.python.fmus: pythonfmu 0.7 with"
        " nhfmu's own FMI layer in C). It has no <code>sources/</code>: the model is the Python"
        " slave in <code>resources/</code> with its copy of nhfmu's physics."
    ]


__all__ = [
    "DOCUMENTATION",
    "PAPER",
    "Page",
    "column_page",
    "controller_page",
    "driven_page",
    "native_build_html",
    "native_runtime_html",
    "pythonfmu_build_html",
    "pythonfmu_runtime_html",
    "render",
    "range_rule",
    "svg_plot",
    "variable_rows",
    "variables_table",
]
