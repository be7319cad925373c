"""Session fixtures: each FMU is built once per test session (about 2 s each), into one folder,
however many pytest-xdist workers run the session (``shared``).

``fmu_path``: NonholonomicColumn_N2.fmu (stepping on its compiled core),
``fmu_reference_stepper``: the same built without it (stepping the reference ``nhfmu.physics``
through scipy); ``fmu_dir``: the folder holding the three FMUs the
co-simulation scenarios use (the column for N = 2 and 3, the driven column for N = 2).
``drawn_figures``: every matplotlib figure saved in the session, with what a reader cannot read
in it (``figure_problems``)."""

from __future__ import annotations

import fcntl
import os
import pickle
import re

import pytest

# every room of the library imported before any test loads a pythonfmu FMU into this process:
# with tests spread over workers (pytest-xdist), a worker that ran an in-process FMU first later
# found nhfmu.fmu without its core (ModuleNotFoundError: nhfmu.fmu.core in the figures' module)
import nhfmu.analysis.summary  # noqa: E402, F401
import nhfmu.fmu.core.sources  # noqa: E402, F401
import nhfmu.fmu.hosting.ensemble  # noqa: E402, F401
import nhfmu.fmu.native.builder  # noqa: E402, F401
import nhfmu.fmu.python.fmus  # noqa: E402, F401
import nhfmu.scenarios.runner  # noqa: E402, F401


def shared(tmp_path_factory, name: str, make):
    """``make(folder)``, once per test session however many xdist workers ask for it: the first
    makes it in ``folder`` (under the session's temporary directory, which the workers' own
    directories share) holding a file lock, the others wait for the lock and unpickle its result.
    A ``make`` that raised leaves no result: the next asking worker tries again (and fails alike).
    The result must be picklable and not changed by its users (copy files before changing them)."""
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # pytest-N/ of pytest-N/popen-gw0/: the session's
    folder = root / f"shared-{name}"
    with open(root / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed
        result = folder / "result.pickle"
        if result.exists():
            return pickle.loads(result.read_bytes())
        folder.mkdir(exist_ok=True)
        value = make(folder)
        result.write_bytes(pickle.dumps(value))
        return value


#: the modules that cost the most CPU (--durations and /usr/bin/time, one process each), costliest
#: first: pytest-xdist's loadfile (with --no-loadscope-reorder, pyproject.toml) hands out modules
#: in collection order as workers finish them, so that the workers end on short modules and
#: together, instead of one idling while the other installs the wheel or draws the figures last.
#: test_doc_tables.py stays in its place after these: by then test_scenarios.py's worker has made
#: the full runs they share (``shared``), and no worker waits for them.
COSTLY_FIRST = (
    "tests/fmu/test_native_fmu.py",
    "tests/fmu/test_stability_outputs.py",
    "tests/test_package.py",
    "tests/figures/test_figures.py",
    "tests/scenarios/test_scenarios.py",
    "tests/physics/test_model.py",
    "tests/analysis/test_sweep.py",
    "tests/fmu/test_platforms.py",
    "tests/analysis/test_hopf.py",
    "tests/test_docs.py",
    "tests/analysis/test_stability.py",
    "tests/analysis/test_equilibria.py",
    "tests/analysis/test_lyapunov.py",
)


def pytest_collection_modifyitems(config, items):
    rank = {name: k for k, name in enumerate(COSTLY_FIRST)}
    root = config.rootpath
    items.sort(key=lambda item: rank.get(item.path.relative_to(root).as_posix(), len(rank)))


def _build(tmp_path_factory, kind, N):
    from nhfmu.fmu.python.fmus import build_driven_fmu, build_fmu

    def make(folder):
        if kind == "reference stepper":
            return build_fmu(N=N, out=folder, compiled_core=False)
        return (build_fmu if kind == "column" else build_driven_fmu)(N=N, out=folder)

    return shared(tmp_path_factory, f"{kind.replace(' ', '_')}_N{N}", make)


#: fmpy's own logger, kept alive for the session: what fmpy's logger proxy is pointed back at
_FMPY_LOGGER = []


def restore_fmpy_logger_proxy():
    """fmpy formats FMU messages in a native proxy (fmpy/logging) with ONE global slot for the
    Python logger it forwards to; every ``addLoggerProxy`` sets it (``fmpy.simulate_fmu(...,
    logger=f)`` does), and the slot keeps pointing at ``f`` after Python has freed it. The next FMU
    that logs through fmpy's default callbacks then calls freed memory: a segfault (seen in the
    suite, in a later module's refused directional derivative). This points the slot at fmpy's
    own printLogMessage again, kept alive here (tests/fmu/test_fmpy_logger_proxy.py)."""
    import sys

    if "fmpy.fmi2" not in sys.modules:
        return
    from ctypes import byref

    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, printLogMessage
    from fmpy.logging import addLoggerProxy

    if not _FMPY_LOGGER:
        _FMPY_LOGGER[:] = [fmi2CallbackFunctions(), fmi2CallbackLoggerTYPE(printLogMessage)]
    callbacks, logger = _FMPY_LOGGER
    callbacks.logger = logger  # addLoggerProxy puts its proxy here and ``logger`` in the slot
    addLoggerProxy(byref(callbacks))


@pytest.fixture(autouse=True)
def fmpy_logger_proxy_restored():
    """After every test, fmpy's logger proxy forwards to a logger that lives (above)."""
    yield
    restore_fmpy_logger_proxy()


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory):
    """The NonholonomicColumn FMU for N = 2."""
    return _build(tmp_path_factory, "column", 2)


@pytest.fixture(scope="session")
def fmu_column_n3(tmp_path_factory):
    return _build(tmp_path_factory, "column", 3)


@pytest.fixture(scope="session")
def fmu_reference_stepper(tmp_path_factory):
    """NonholonomicColumn_N2.fmu built without its compiled core (as without a C compiler): it
    steps the reference ``nhfmu.physics`` through scipy
    (``nhfmu.fmu.stepping.reference_stepper``)."""
    return _build(tmp_path_factory, "reference stepper", 2)


@pytest.fixture(scope="session")
def fmu_reference_stepper_n3(tmp_path_factory):
    return _build(tmp_path_factory, "reference stepper", 3)


@pytest.fixture(scope="session")
def fmu_driven(tmp_path_factory):
    """The NonholonomicDriven FMU for N = 2."""
    return _build(tmp_path_factory, "driven", 2)


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory, fmu_path, fmu_column_n3, fmu_driven):
    """The folder of the three FMUs the co-simulation scenarios use (copies: the scenarios look
    for them by name in one folder)."""
    import shutil

    from nhfmu.fmu.building.compiler import host_flags

    def make(folder):
        for fmu in (fmu_path, fmu_column_n3, fmu_driven):
            shutil.copy2(fmu, folder / fmu.name)
            if host_flags():  # built with them: ensure_fmu keeps them (its stamp)
                (folder / f"{fmu.name}.flags").write_text(" ".join(host_flags()))
        return folder

    return shared(tmp_path_factory, "fmu_dir", make)


@pytest.fixture(scope="session")
def reference_100(tmp_path_factory):
    """theta, X, omega at 100 s of the default case, both constraints (keyed by their FMU codes
    1, 2), DOP853 at rtol 1e-12."""
    from nhfmu.physics.dynamics import integrate
    from nhfmu.physics.parameters import default_parameters

    def make(folder):
        out = {}
        for code, name in ((1, "skate"), (2, "violin")):
            tr = integrate(
                default_parameters(2, constraint=name),
                100.0,
                rtol=1e-12,
                atol=1e-14,
                t_eval=[100.0],
            )
            out[code] = tr.y[-1]
        return out

    return shared(tmp_path_factory, "reference_100", make)


# --- what the figures show a reader ---------------------------------------------------------------
#: a unit in an axis label, e.g. [s], [rad/s], [N m], [1] (a dimensionless quantity)
_UNIT = re.compile(r"\[[^\[\]]+\]")


def _shows_scale(axis) -> bool:
    """Whether an axis prints numbers (tick labels) a reader must know the unit of."""
    return axis.get_visible() and any(
        t.get_visible() and t.get_text() for t in axis.get_ticklabels()
    )


def _all_axes(fig):
    return list(fig.axes) + [a for sub in getattr(fig, "subfigs", []) for a in _all_axes(sub)]


def _reference_segments(fig):
    """(label, display bbox) of every straight horizontal or vertical line (axhline, axvline:
    thresholds, critical loads) clipped to its axes."""
    from matplotlib.transforms import Bbox

    out = []
    for ax in _all_axes(fig):
        for line in ax.get_lines():
            xy = line.get_xydata()
            if len(xy) != 2 or not line.get_visible():
                continue
            (x0, y0), (x1, y1) = line.get_transform().transform(xy)
            if abs(x0 - x1) > 0.5 and abs(y0 - y1) > 0.5:
                continue  # not straight along an axis
            box = Bbox.intersection(
                Bbox([[min(x0, x1), min(y0, y1)], [max(x0, x1), max(y0, y1)]]).padded(0.5), ax.bbox
            )
            if box is not None:
                out.append((line.get_label(), box))
    return out


def figure_problems(fig) -> list[str]:
    """What a reader cannot read in a drawn figure: an axis printing numbers without a label that
    names a quantity and its unit, a legend covering a reference line."""
    problems = []
    for ax in _all_axes(fig):
        if not ax.get_visible():
            continue
        where = ax.get_title() or getattr(fig, "get_suptitle", str)()
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            if not _shows_scale(axis):
                continue
            label = axis.get_label_text()
            quantity = _UNIT.sub("", label).strip()
            if not _UNIT.search(label) or not quantity:
                problems.append(f"{where!r}: {name} axis {label!r} lacks a quantity or a unit")
    renderer = fig.canvas.get_renderer()
    for ax in _all_axes(fig):
        legend = ax.get_legend()
        if legend is None:
            continue
        box = legend.get_window_extent(renderer)
        for label, segment in _reference_segments(fig):
            if box.overlaps(segment):
                problems.append(f"{ax.get_title()!r}: the legend covers the line {label!r}")
    return problems


@pytest.fixture(scope="session", autouse=True)
def drawn_figures():
    """Every figure saved during the session (savefig: the PNGs, the first frame of a GIF): its
    file (or '<frame>' of an animation) -> ``figure_problems`` of it, as drawn."""
    from matplotlib.figure import Figure

    record: dict[str, list[str]] = {}
    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        result = original(self, fname, *args, **kwargs)
        key = str(fname) if isinstance(fname, (str, os.PathLike)) else f"<frame of {id(self)}>"
        if key not in record:
            record[key] = figure_problems(self)
        return result

    Figure.savefig = savefig
    yield record
    Figure.savefig = original
