"""The documentation runs as printed: every ```python block of README.md and docs/ is executed
(one test per page, the page's blocks in order in one namespace, in an empty working folder whose
fmus/ holds the FMUs the blocks open, built once per session), except a block preceded by
``<!-- not run: reason -->``, whose reason names what covers it; a block that takes more than a few
seconds has its cost stated in the text before it; every relative link resolves."""

from __future__ import annotations

import re
import shutil
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", ROOT / "fmus" / "README.md"]
PAGES += sorted((ROOT / "docs").rglob("*.md"))

BLOCK = re.compile(r"^```python\n(.*?)^```", flags=re.S | re.M)
NOT_RUN = re.compile(r"<!-- not run: (.+?) -->\s*$", flags=re.S)
#: a cost as the pages write it: "about 5 s", "~30 s", "5 minutes", "(2 s)"
COST = re.compile(r"\d+(\.\d+)?\s*(s|seconds?|min|minutes?)\b")
#: a block that runs longer than this must have its cost stated before it
FEW_SECONDS = 5.0
#: Markdown links and images, [text](target) (targets with a scheme are not checked)
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def blocks(text: str) -> list[tuple[str, str, str | None]]:
    """(the text before the block since the previous one, the code, the not-run reason or None)"""
    found, start = [], 0
    for match in BLOCK.finditer(text):
        before = text[start : match.start()]
        reason = NOT_RUN.search(before)
        found.append((before, match.group(1), reason.group(1) if reason else None))
        start = match.end()
    return found


def relative(page: Path) -> str:
    return str(page.relative_to(ROOT))


RUN_PAGES = [relative(p) for p in PAGES if any(r is None for *_, r in blocks(p.read_text()))]


def test_the_pages_and_their_blocks_are_found():
    """The parser sees the blocks the pages hold: the runnable ones and the marked ones."""
    assert {"docs/getting-started.md", "docs/cosimulation.md"} <= set(RUN_PAGES)
    marked = [r for p in PAGES for *_, r in blocks(p.read_text()) if r is not None]
    assert len(marked) >= 4 and all(len(reason) > 20 for reason in marked)


def test_a_marked_block_is_skipped_and_an_unmarked_one_is_not():
    text = (
        "Text.\n\n<!-- not run: a reason long enough -->\n```python\nskipped\n```\n\n"
        "More text, about 3 s.\n\n```python\nrun\n```\n"
    )
    (b1, c1, r1), (b2, c2, r2) = blocks(text)
    assert (c1, r1) == ("skipped\n", "a reason long enough") and (c2, r2) == ("run\n", None)
    assert COST.search(b2) and not COST.search(b1)


@pytest.fixture(scope="session")
def doc_fmus(tmp_path_factory, fmu_path):
    """The FMUs the pages' blocks open under fmus/: the pythonfmu column (the session's) and the
    native FMI 3.0 column."""
    from nhfmu.fmu.native.build import build_native_fmu

    folder = tmp_path_factory.mktemp("doc_fmus")
    shutil.copy(fmu_path, folder / fmu_path.name)
    build_native_fmu(N=2, out=folder, fmi=3)
    return folder


@pytest.mark.parametrize("page", RUN_PAGES)
def test_page_blocks_run(page, doc_fmus, tmp_path, monkeypatch):
    """The page's runnable blocks, in order in one namespace and an empty folder with fmus/;
    each that takes longer than a few seconds has its cost stated in the text before it."""
    text = (ROOT / page).read_text()
    shutil.copytree(doc_fmus, tmp_path / "fmus")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__docs__"}
    for n, (before, code, reason) in enumerate(blocks(text), 1):
        if reason is not None:
            continue
        start = time.perf_counter()
        exec(compile(code, f"{page}, block {n}", "exec"), namespace)
        took = time.perf_counter() - start
        assert took < FEW_SECONDS or COST.search(before), (
            f"{page}, block {n} took {took:.1f} s: state its cost in the text before it"
        )


def links(page: Path) -> list[str]:
    text = re.sub(r"^```.*?^```", "", page.read_text(), flags=re.S | re.M)  # not in code
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]


@pytest.mark.parametrize("page", [relative(p) for p in PAGES])
def test_relative_links_resolve(page):
    """Every relative link and image of the page names a file that exists (as on GitHub; the
    anchors are checked by ``mkdocs build --strict``)."""
    path = ROOT / page
    missing = [t for t in links(path) if not (path.parent / t.split("#")[0]).exists()]
    assert not missing, f"{page}: broken links {missing}"


def test_the_link_check_sees_links():
    assert "docs/getting-started.md" in links(ROOT / "README.md")
    assert "figures/gallery.md" in links(ROOT / "docs" / "reproducing-the-paper.md")


#: a dotted name of the package as prose, docstrings and comments write it
DOTTED = re.compile(r"(?<![\w./-])nhfmu(?:\.[A-Za-z_]\w*)+")


def _resolves(dotted: str) -> bool:
    """The longest importable module of ``dotted``, then attributes down to its end."""
    import importlib

    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            found = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        return all((found := getattr(found, attr, None)) is not None for attr in parts[cut:])
    return False


def test_every_name_of_the_package_the_text_gives_exists():
    """Docstrings, comments (also the C sources'), the pages and the tests name modules and
    objects that exist (names of an older layout were left: model.Column and simulation at the
    package's top)."""
    sources = [*(ROOT / "nhfmu").rglob("*.py"), *(ROOT / "tests").rglob("*.py")]
    sources += [p for ext in ("*.c", "*.h", "*.inc") for p in (ROOT / "nhfmu").rglob(ext)]
    sources += [*(ROOT / "cosim").rglob("*.py"), *PAGES]
    missing = {
        name: str(path.relative_to(ROOT))
        for path in sources
        for name in (m.rstrip(".") for m in DOTTED.findall(path.read_text()))
        if not _resolves(name)
    }
    assert not missing, missing
    old = ".".join(["nhfmu", "model", "Column"])  # not written whole: the scan would find it
    assert not _resolves(old) and _resolves("nhfmu.physics.model.Column")


def _caption_of(page: str, image: str) -> str:
    """The paragraph after ``image`` on ``page`` (the italic caption)."""
    text = (ROOT / page).read_text()
    return text.split(f"]({image})", 1)[1].strip().split("\n\n", 1)[0]


@pytest.mark.parametrize(
    "page, image",
    [
        ("README.md", "docs/limit_cycles.png"),
        ("docs/index.md", "limit_cycles.png"),
        ("docs/cosimulation.md", "limit_cycles.png"),
    ],
)
def test_the_two_row_limit_cycle_figure_names_what_draws_it(page, image):
    """Skate and violin bow, two rows: the script of scenario 1 draws them; ``nhfmu demo`` runs
    the skate only (nhfmu.scenarios.demo), so a caption that names it says so."""
    import inspect

    from nhfmu.scenarios import demo

    assert 'constraints=("skate",)' in inspect.getsource(demo.run_demo)
    caption = " ".join(_caption_of(page, image).split())
    assert "`python cosim/limit_cycles.py`" in caption, caption
    if "nhfmu demo" in caption:
        assert "`nhfmu demo` draws the skate row" in caption, caption


@pytest.mark.parametrize(
    "page", ["docs/index.md", "docs/getting-started.md", "docs/command-line.md"]
)
def test_the_demo_s_difference_is_quoted_as_the_bound_it_checks(page):
    """Not one machine's digits (4e-8 rad/s where the demo printed 7.6e-9): the bound the demo
    itself checks, relative to each state's range."""
    from nhfmu.scenarios.demo import AGREEMENT

    text = " ".join((ROOT / page).read_text().split())
    bound = f"{AGREEMENT:.0e}".replace("e-0", "e-")  # 1e-6, as the pages write it
    assert f"below {bound} of each state's range" in text
    assert not re.search(r"difference[^.|]*\de-\d+ rad/s", text)
