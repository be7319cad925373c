"""documentation/index.html inside every FMU (nhfmu.fmu.documentation): the native and the
pythonfmu column FMUs for N = 2 and 3, the driven FMU and the LQR controller FMU. Each page parses
as HTML (strictly, as browsers do) and as XML, needs nothing outside itself, lists the
modelDescription's variables one by one and prints the stability numbers of the analysis."""

from __future__ import annotations

import re
import sys
import zipfile
from xml.etree import ElementTree as ET

import html5lib
import numpy as np
import pytest

from nhfmu.analysis.hopf import hopf_point
from nhfmu.analysis.stability import critical_loads, eigenvalues
from nhfmu.fmu.documentation import DOCUMENTATION, PAPER
from nhfmu.fmu.native.builder import build_controller_fmu, build_native_fmu
from nhfmu.fmu.python.fmus import build_driven_fmu, build_fmu
from nhfmu.physics.parameters import default_parameters


@pytest.fixture(scope="module")
def fmus(loop_components, tmp_path_factory):
    """{(kind, N): .fmu path} of every kind of FMU the project builds."""
    design, native_2, controller = loop_components
    folder = tmp_path_factory.mktemp("documented")
    return {
        ("native", 2): native_2,
        ("native", 3): build_native_fmu(3, folder),
        ("native FMI 3.0", 2): build_native_fmu(2, folder, fmi=3),
        ("pythonfmu", 2): build_fmu(2, folder),
        ("pythonfmu", 3): build_fmu(3, folder, compiled_core=False),
        ("driven", 2): build_driven_fmu(2, folder),
        ("controller", 2): controller,
        ("controller FMI 3.0", 2): build_controller_fmu(design, folder, fmi=3),
    }


def _read(fmu, name):
    with zipfile.ZipFile(fmu) as z:
        return z.read(name)


@pytest.fixture(scope="module")
def pages(fmus):
    """{key: (the page's bytes, its tree as html5lib parses it)}; a parse error raises."""
    parser = html5lib.HTMLParser(strict=True, namespaceHTMLElements=False)
    out = {}
    for key, fmu in fmus.items():
        data = _read(fmu, DOCUMENTATION)
        out[key] = data, parser.parse(data)
    return out


def _text(element) -> str:
    return "".join(element.itertext()).strip()


def _by_id(tree, key: str) -> str:
    (element,) = [e for e in tree.iter() if e.get("id") == key]
    return _text(element)


def test_every_fmu_has_a_self_contained_valid_small_page(pages):
    for key, (data, tree) in pages.items():
        assert data.startswith(b"<!DOCTYPE html>"), key
        ET.fromstring(data.split(b"\n", 1)[1])  # well-formed XML too
        assert tree.find("head/title").text.startswith(("Nonholonomic", "LqrController"))
        # no external asset: no src, no href, no url(...), no import
        text = data.decode()
        assert not re.search(r"\b(src|href)\s*=|url\(|@import", text), key
        assert len(data) < 40_000, (key, len(data))
        assert tree.find(".//figure/{http://www.w3.org/2000/svg}svg") is not None, key
        citation = _by_id(tree, "citation")
        assert PAPER["title"] in citation and "Cazzolli" in citation and "Bigoni" in citation


def test_html_parser_refuses_what_it_must(pages):
    """The strict parser the test above relies on fails on a broken page (an unclosed table in a
    list item, a stray end tag)."""
    parser = html5lib.HTMLParser(strict=True, namespaceHTMLElements=False)
    data = pages["native", 2][0]
    with pytest.raises(html5lib.html5parser.ParseError):
        parser.parse(data.replace(b"</ul>", b"</ol>", 1))


def _model_description_rows(fmu):
    root = ET.fromstring(_read(fmu, "modelDescription.xml"))
    rows = []
    for sv in root.find("ModelVariables"):
        # FMI 2.0: <ScalarVariable> holds the typed element; FMI 3.0: the variable is typed
        (typed,) = list(sv) if root.get("fmiVersion") == "2.0" else [sv]
        rows.append(
            {
                "vr": sv.get("valueReference"),
                "name": sv.get("name"),
                "causality": sv.get("causality"),
                "variability": sv.get("variability"),
                "type": typed.tag,
                "unit": typed.get("unit") or "",
                "min": typed.get("min") or "",
                "max": typed.get("max") or "",
                "start": typed.get("start") or "",
                "description": sv.get("description"),
            }
        )
    return root, rows


def _page_rows(tree):
    (table,) = [t for t in tree.iter("table") if t.get("id") == "variables"]
    head = [_text(th) for th in table.find("thead/tr")]
    rows = []
    for tr in table.find("tbody"):
        row = dict(zip(head, (_text(td) for td in tr), strict=True))
        row["vr"] = tr.get("id").removeprefix("vr")
        rows.append(row)
    return rows


def test_variable_table_is_the_model_descriptions(fmus, pages):
    """Row for row the modelDescription's variables read back from both: value reference, name,
    causality, variability, type, unit, min, max, description as written; start to 16 digits
    (pythonfmu writes 16, the native builds the shortest repr)."""
    for key, fmu in fmus.items():
        root, expected = _model_description_rows(fmu)
        got = _page_rows(pages[key][1])
        assert len(got) == len(expected) > 0, key
        for mine, theirs in zip(got, expected, strict=True):
            start = (mine.pop("start"), theirs.pop("start"))
            for side, sign in (("min", ">"), ("max", "<")):  # an open bound: the page's rule
                rule = mine[side].removeprefix(f"{sign} ")
                if rule != mine[side]:
                    declared, bound = float(theirs[side]), float(rule)
                    inside = declared > bound if sign == ">" else declared < bound
                    # the nearest float inside, the smallest normal one for 0
                    assert inside and abs(declared - bound) <= max(
                        sys.float_info.min, 2 * abs(np.spacing(bound))
                    ), (key, mine["name"])
                    mine[side] = theirs[side]
            assert mine == theirs, key
            assert (start[0] == "") == (start[1] == ""), (key, mine["name"])
            if start[1]:
                assert float(start[0]) == pytest.approx(float(start[1]), rel=1e-15, abs=0)
        assert _by_id(pages[key][1], "description") == root.get("description")


@pytest.mark.parametrize("kind", ["native", "pythonfmu"])
@pytest.mark.parametrize("N", [2, 3])
def test_page_prints_the_analysis_at_the_fmus_defaults(pages, kind, N):
    """The flutter and divergence loads as critical_loads gives them (to the 6 decimals shown),
    the eigenvalues at the default load to the 6 digits shown, the Hopf type of hopf_point."""
    tree = pages[kind, N][1]
    params = default_parameters(N)
    loads = critical_loads(params)
    for key, value in (("flutter-load", loads.flutter), ("divergence-load", loads.divergence)):
        number, unit = _by_id(tree, key).split()
        assert unit == "N" and len(number.split(".")[1]) == 6
        assert abs(float(number) - value) <= 0.5e-6
    printed = [
        complex(z.replace(" ", "").replace("−", "-").replace("i", "j"))
        for z in _by_id(tree, "eigenvalues").split(",")
    ]
    lam = eigenvalues(params)
    assert len(printed) == 2 * N

    def order(z):
        return (-round(z.real, 4), -z.imag)

    for a, b in zip(sorted(printed, key=order), sorted(lam, key=order), strict=True):
        assert abs(a - b) <= 5e-6 * max(1.0, abs(b))
    assert _by_id(tree, "hopf").endswith(hopf_point(params, loads.flutter).kind)
    assert _by_id(tree, "verdict").startswith("unstable")  # the default F = 1.1 F_cr flutters
    if N == 2:  # the paper's headline case: 76.338 and 108.916 with c_i = 1.5
        assert float(_by_id(tree, "flutter-load").split()[0]) == pytest.approx(76.338, abs=5e-4)
        assert float(_by_id(tree, "divergence-load").split()[0]) == pytest.approx(108.916, abs=5e-4)


def test_controller_page_prints_its_design(pages, loop_components):
    design = loop_components[0]
    tree = pages["controller", 2][1]
    assert _by_id(tree, "design-load") == f"F = {design.params.F:.6g} N"
    for key, poles in (("closed-poles", design.closed_poles), ("open-poles", design.open_poles)):
        printed = [
            complex(z.replace(" ", "").replace("−", "-").replace("i", "j"))
            for z in _by_id(tree, key).split(",")
        ]
        assert np.allclose(printed, poles, rtol=1e-5, atol=1e-6), key
    assert max(p.real for p in design.closed_poles) < 0 < max(p.real for p in design.open_poles)


def test_pages_say_how_to_build_and_run(fmus, pages):
    """Native: the sources/ it carries and the C runtime only; pythonfmu: the building Python.
    The analysis stays out of the FMU: its copy of nhfmu holds no analysis, no documentation
    module."""
    for key, fmu in fmus.items():
        text = _text(pages[key][1])
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
        if key[0].split()[0] in ("native", "controller"):
            sources = [n.removeprefix("sources/") for n in names if n.startswith("sources/")]
            assert sources and all(s in text for s in sources if s.endswith(".c")), key
            assert "C runtime only" in text
        else:
            assert sys.executable in text and "numpy" in text, key
            assert not any("/analysis/" in n or n.endswith("documentation.py") for n in names)


def test_page_of_a_column_without_critical_loads():
    """One bar (F = 0 by default): no flutter, no divergence found; the page says so, its figure
    spans up to the rigid bar's Euler load k_1 / L, and it parses (the build of N = 1 failed on
    the figure's empty load range)."""
    from nhfmu.fmu.documentation import column_page
    from nhfmu.fmu.variables import native_variables

    data = column_page(
        1, native_variables(1), "one bar", "NonholonomicColumnNative_N1", "2.0", [], ""
    )
    tree = html5lib.HTMLParser(strict=True, namespaceHTMLElements=False).parse(data)
    assert _by_id(tree, "flutter-load") == _by_id(tree, "divergence-load") == "none found"
    assert _by_id(tree, "verdict") == "stable" and _by_id(tree, "hopf") == "not applicable"
    texts = [t.text for t in tree.iter("{http://www.w3.org/2000/svg}text")]
    ticks = [float(t) for t in texts if re.fullmatch(r"-?[0-9.]+", t)]
    assert max(ticks) == pytest.approx(60.0)  # 1.2 x k_1 / L = 60 N, ticks every 10 or 20


def test_the_heading_counts_the_rows_listed(pages):
    """'Variables (n)': n is the number of rows of the table (FMI 3.0's ``time`` among them)."""
    for key, (_, tree) in pages.items():
        (heading,) = [h for h in tree.iter("h2") if _text(h).startswith("Variables")]
        assert _text(heading) == f"Variables ({len(_page_rows(tree))})", key
    assert _page_rows(pages["native FMI 3.0", 2][1])[0]["name"] == "time"


def test_open_bounds_show_the_rule_not_the_float_inside(pages):
    rows = {r["name"]: r for r in _page_rows(pages["native FMI 3.0", 2][1])}
    assert rows["l[1]"]["min"] == rows["k[2]"]["min"] == "> 0"
    assert rows["beta0"]["min"] == "> -1.5707963267948966"
    assert rows["beta0"]["max"] == "< 1.5707963267948966"
    assert rows["m[1]"]["min"] == "0.0" and rows["rtol"]["min"] == "1e-14"  # closed: as declared


def test_citation_names_the_journal_and_the_doi(pages):
    for key, (_, tree) in pages.items():
        citation = _by_id(tree, "citation")
        assert citation.endswith(
            "Journal of the Mechanics and Physics of Solids 138, 103919 (2020), "
            "doi:10.1016/j.jmps.2020.103919."
        ), key


@pytest.mark.parametrize("N", [1, 3])
def test_each_index_s_description_names_its_own_bars(N):
    """A per-bar variable's description names bar i or hinge i and at most the bar before it
    (the block for i = 1), not another index's (k[2] said 'k[1] joins the block to bar 1')."""
    from nhfmu.fmu.variables import driven_fmu_variables, native_variables

    variables = native_variables(N) + driven_fmu_variables(N)
    for v in variables:
        if v.index is None:
            continue
        named = {int(n) for n in re.findall(r"(?:\bbar |\bhinge |\[)(\d+)", v.description)}
        assert named and named <= {v.index - 1, v.index} - {0}, (v.name, v.description)
    by_name = {v.name: v.description for v in native_variables(N)}
    assert "hinge 1, which joins the block to bar 1" in by_name["k[1]"]
    assert by_name["torque[1]"] == "torque at hinge 1, turning bar 1 against the block"
    if N == 3:
        assert "hinge 3, which joins bar 2 to bar 3" in by_name["k[3]"]
        assert by_name["torque[2]"] == "torque at hinge 2, turning bar 2 against bar 1"
