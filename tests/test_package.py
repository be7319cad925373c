"""The package as a whole: its layers import in one direction, ``import nhfmu`` and ``analyze``
load no FMU tooling, and a wheel installed in a fresh virtual environment runs every command
from an empty folder."""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "nhfmu"

#: what each layer may import of nhfmu (besides itself): one direction, physics at the bottom;
#: ``_text`` (wording helpers) only from the layers an FMU never carries
ALLOWED = {
    "physics": {"errors", "physics"},
    "analysis": {"errors", "physics", "analysis"},
    "linear": {"errors", "physics", "analysis", "linear"},
    "fmu": {"errors", "physics", "analysis", "linear", "fmu"},
    "scenarios": {"errors", "_text", "physics", "analysis", "linear", "fmu", "scenarios"},
    "figures": {"errors", "_text", "physics", "analysis", "linear", "fmu", "scenarios", "figures"},
}
#: the modules an FMU carries and runs (nhfmu.fmu.building.pythonfmu.RUNTIME_PARTS): physics and
#: each other only
FMU_RUNTIME = (
    "nhfmu.fmu.variables",
    "nhfmu.fmu.core.integrator",
    "nhfmu.fmu.descriptions",
    "nhfmu.fmu.stepping",
    "nhfmu.fmu.python.slave",
    "nhfmu.fmu.python.fmu_state",
    "nhfmu.fmu.python.lifecycle",
    "nhfmu.fmu.python.variable_access",
)
FMU_TOOLING = ("fmpy", "pythonfmu")


def _is_module(dotted: str) -> bool:
    path = REPO.joinpath(*dotted.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def _imports(path: Path) -> list[tuple[str, str]]:
    """(imported module as a dotted path, the statement) of one source file: relative imports
    resolved against the file's package, ``from package import module`` as the module."""
    package = list(path.relative_to(REPO).with_suffix("").parts[:-1])
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.append((sub if _is_module(sub) else target, ast.unparse(node)))
        elif isinstance(node, ast.Import):
            found += [(a.name, ast.unparse(node)) for a in node.names]
    return found


def _runtime_module(module: str) -> bool:
    """A module an FMU may import at run time: nhfmu (its lazy __init__), errors, physics, and the
    FMU runtime modules."""
    parts = module.split(".")
    if parts[0] != "nhfmu":
        return True
    if len(parts) == 1 or parts[1] in ("errors", "physics") or module == "nhfmu.fmu":
        return True
    return any(module == r or module.startswith(r + ".") for r in FMU_RUNTIME)


def test_layers_import_in_one_direction():
    """physics <- analysis <- linear; physics <- fmu (its runtime part imports nothing else);
    the figures on top of everything; fmpy and pythonfmu only in nhfmu.fmu and
    nhfmu.scenarios."""
    problems = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        layer = rel.parts[0] if len(rel.parts) > 1 else None
        dotted = ".".join(("nhfmu", *rel.with_suffix("").parts))
        runtime = _runtime_module(dotted) and layer == "fmu" or "resources" in rel.parts
        for module, text in _imports(path):
            parts = module.split(".")
            if parts[0] in FMU_TOOLING and layer not in ("fmu", "scenarios"):
                problems.append(f"{rel}: {text}")
            if parts[0] != "nhfmu" or len(parts) < 2 or layer is None:
                continue
            if parts[1] not in ALLOWED[layer] or (runtime and not _runtime_module(module)):
                problems.append(f"{rel}: {text}")
    assert problems == []


def test_layer_check_catches_an_upward_import(tmp_path):
    """The check above sees a physics module importing the analysis (the kind of edit it guards)."""
    bad = PACKAGE / "physics" / "_upward_probe.py"
    bad.write_text("from ..analysis.stability import critical_loads\n")
    try:
        with pytest.raises(AssertionError):
            test_layers_import_in_one_direction()
    finally:
        bad.unlink()


def _module_graph() -> dict[str, set[str]]:
    """Every nhfmu module (dotted) -> the nhfmu modules it imports anywhere (also inside functions),
    a package standing for its ``__init__``."""
    graph = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        if "resources" in path.parts:  # the slave scripts import the FMU's copy, not the package
            continue
        rel = path.relative_to(REPO).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        graph[name] = {m for m, _ in _imports(path) if m.split(".")[0] == "nhfmu" and m != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_two_modules_import_each_other():
    """No import cycle among nhfmu's modules, direct or through others, lazy imports included
    (a package's ``__init__`` importing its own submodules lazily aside: ``nhfmu`` itself imports
    nothing below it at import time)."""
    graph = _module_graph()
    graph["nhfmu"] = set()  # its names load lazily (``__getattr__``); only errors at import time
    assert _cycles(graph) == []


def test_cycle_check_sees_a_cycle():
    """The check above finds the kind of pair it guards against (a lazy import back)."""
    graph = _module_graph()
    graph["nhfmu"] = set()
    graph["nhfmu.analysis.equilibria"].add("nhfmu.analysis.stability")
    assert ["nhfmu.analysis.equilibria", "nhfmu.analysis.stability"] in _cycles(graph)


def test_import_and_analyze_load_no_fmu_tooling():
    code = (
        "import sys, nhfmu\n"
        "r = nhfmu.analyze(nhfmu.default_parameters())\n"
        "print(round(r['flutter_load'], 6), sorted(m for m in sys.modules if m.split('.')[0] in "
        f"{FMU_TOOLING!r}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split(" ", 1) == ["76.33797", "[]\n"]


def test_every_refusal_derives_from_one_base():
    import nhfmu.errors as errors

    classes = [getattr(errors, n) for n in errors.__all__]
    assert all(issubclass(c, errors.NhfmuError) for c in classes)
    defined = []
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and any(
                getattr(b, "id", getattr(b, "attr", "")).endswith(("Error", "Exception"))
                for b in node.bases
            ):
                defined.append(f"{path.relative_to(PACKAGE)}:{node.name}")
    assert all(d.startswith("errors.py:") for d in defined), defined


# --- the wheel, installed -----------------------------------------------------------------------
def _run(cmd, cwd, env, timeout=600):
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, (
        f"{' '.join(map(str, cmd))}\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}"
    )
    return res.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A wheel of this checkout installed (with its dependencies) in a fresh virtual environment;
    returns (its bin folder, an empty working folder, the environment for commands). The venv
    lies in a git work tree that ignores it, as in the README's quick start (a venv in a
    checkout): the installed copy must not be taken for a checkout of the package."""
    root = tmp_path_factory.mktemp("wheel")
    git = shutil.which("git")
    if git is not None:
        (root / ".gitignore").write_text("venv/\ndist/\n")
        subprocess.run([git, "init", "-q"], cwd=root, check=True)
        subprocess.run([git, "add", ".gitignore"], cwd=root, check=True)
    env = {
        "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
        "HOME": os.environ.get("HOME", str(root)),
        "PIP_DISABLE_PIP_VERSION_CHECK": "1",
    }
    for key in ("PIP_INDEX_URL", "PIP_EXTRA_INDEX_URL", "PIP_FIND_LINKS", "PIP_CONFIG_FILE"):
        if key in os.environ:
            env[key] = os.environ[key]
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "-q",
            "-w",
            str(root / "dist"),
            str(REPO),
        ],
        root,
        env,
    )
    wheels = list((root / "dist").glob("nhfmu-*.whl"))
    assert len(wheels) == 1
    venv.create(root / "venv", with_pip=True)
    bin_dir = root / "venv" / "bin"
    _run([str(bin_dir / "python"), "-m", "pip", "install", "-q", str(wheels[0])], root, env)
    work = root / "empty"
    work.mkdir()
    return bin_dir, work, env


def test_wheel_holds_the_package_data(installed):
    bin_dir, work, env = installed
    out = _run(
        [
            str(bin_dir / "python"),
            "-c",
            "import nhfmu, nhfmu.fmu.building.pythonfmu as b; print(nhfmu.__file__); "
            "print(sorted(p.name for p in b.RESOURCES.iterdir()))",
        ],
        work,
        env,
    )
    location, resources = out.splitlines()
    assert str(bin_dir.parent) in location  # the installed copy, not this checkout
    assert {
        "nonholonomic_column.py",
        "nonholonomic_driven.py",
        "nhfmu_bootstrap.py",
        "fmu_shim.c",
    } <= set(eval(resources))


def test_installed_commands_run_from_an_empty_folder(installed):
    bin_dir, work, env = installed
    nhfmu = str(bin_dir / "nhfmu")
    built = [
        Path(_run([nhfmu, "build"], work, env).strip()),
        Path(_run([nhfmu, "build", "--bars", "3"], work, env).strip()),
    ]
    assert [p.name for p in built] == ["NonholonomicColumn_N2.fmu", "NonholonomicColumn_N3.fmu"]
    assert all(p.parent == work / "fmus" and p.stat().st_size > 10_000 for p in built)
    report = _run(
        [
            str(bin_dir / "python"),
            "-c",
            "import sys, json, fmpy.validation as v; "
            "print(json.dumps([v.validate_fmu(p) for p in sys.argv[1:]]))",
            *map(str, built),
        ],
        work,
        env,
    )
    assert json.loads(report) == [[], []]
    for fmu, flutter in zip(built, ("76.337970 N", "3.937921 N"), strict=True):
        assert f'id="flutter-load">{flutter}<' in _documentation(fmu)
    summary = json.loads(_run([nhfmu, "analyze", "--json"], work, env))
    assert summary["flutter_load"] == pytest.approx(76.33797, abs=1e-5)
    written = _run([nhfmu, "statespace", "--out", "lin.json"], work, env).strip()
    assert json.loads((work / written).read_text())["format"] == "nhfmu-statespace"
    demo = _run([nhfmu, "demo"], work, env)
    assert "limit cycle checks passed" in demo
    assert (work / "cosim" / "output" / "limit_cycles.png").stat().st_size > 10_000


def test_installed_wheel_builds_the_native_fmu(installed):
    """The native FMU's C sources are package data: the installed wheel builds it from an empty
    folder, and it validates and runs."""
    bin_dir, work, env = installed
    built = Path(_run([str(bin_dir / "nhfmu"), "build", "--native"], work, env).strip())
    assert built == work / "fmus" / "NonholonomicColumnNative_N2.fmu"
    out = _run(
        [
            str(bin_dir / "python"),
            "-c",
            "import sys, json, fmpy, fmpy.validation as v; r = fmpy.simulate_fmu(sys.argv[1]); "
            "print(json.dumps([v.validate_fmu(sys.argv[1]), float(r['theta[1]'][-1])]))",
            str(built),
        ],
        work,
        env,
    )
    problems, theta = json.loads(out)
    assert problems == [] and 0.1 < abs(theta) < 3  # on the limit cycle at 200 s
    assert 'id="flutter-load">76.337970 N<' in _documentation(built)


def _documentation(fmu) -> str:
    """The page an installed build wrote into ``fmu`` (nhfmu.fmu.documentation)."""
    import zipfile

    with zipfile.ZipFile(fmu) as z:
        return z.read("documentation/index.html").decode()
