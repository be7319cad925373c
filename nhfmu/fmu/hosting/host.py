"""One fmpy host for the project's FMUs: the library's FMU experiments, the scenarios, the tests.

``FmuInstance`` is one co-simulation instance through fmpy's ``FMU2Slave``: values set and read
by name, initialization, steps, FMU states. It collects the FMU's log messages, and any call that
returns a status other than fmi2OK raises ``nhfmu.errors.FmuError`` carrying the messages that
call logged. ``ColumnInstance`` adds what the column's experiments need (start in a given state
with given inputs, read the state back).

An FMU file is extracted and its model description read once per process (``unzipped``,
``model_description``): every instance of it shares the folder, and fmpy loads its binary once.
A file that is no valid FMU (truncated, corrupt) is ``InvalidFmuError`` in one line
(``check_fmu``; ``check_runnable_fmu`` also wants its binary for this platform), and a failed
extraction leaves no folder behind.
"""

from __future__ import annotations

import atexit
import ctypes
import math
import os
import shutil
import tempfile
import zipfile
import zlib
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from ...errors import FmuError, InvalidFmuError, OutputGridError, ParameterError
from ...physics.parameters import Parameters

_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
_EXTRACTED: dict[tuple, str] = {}
_DESCRIPTIONS: dict[tuple, object] = {}
_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


def _remove_extracted() -> None:
    for folder in _EXTRACTED.values():
        shutil.rmtree(folder, ignore_errors=True)
    _EXTRACTED.clear()


atexit.register(_remove_extracted)


def _file_key(fmu_path) -> tuple:
    path = Path(fmu_path).resolve()
    stat = path.stat()
    return str(path), stat.st_mtime_ns, stat.st_size


#: the memory a run's result grid may take (bytes) unless the call or the environment variable
#: NHFMU_MEMORY_BUDGET (bytes, e.g. 8e9) says otherwise
DEFAULT_MEMORY_BUDGET = 2 * 2**30
#: fmpy's recorder holds each row as a tuple of Python floats (a list slot, a tuple header, a float
#: object and a pointer per value) and then copies the rows into a NumPy array: bytes per row
FMPY_ROW_BYTES, FMPY_VALUE_BYTES = 48, 40


def memory_budget(budget: float | None = None) -> int:
    """The memory budget in bytes: ``budget``, else NHFMU_MEMORY_BUDGET, else
    ``DEFAULT_MEMORY_BUDGET``."""
    source = "memory_budget"
    if budget is None:
        text = os.environ.get("NHFMU_MEMORY_BUDGET")
        if text is None:
            return DEFAULT_MEMORY_BUDGET
        source = "NHFMU_MEMORY_BUDGET"
        try:
            budget = float(text)
        except ValueError:
            raise ParameterError(source, text, "a number of bytes > 0, e.g. 8e9") from None
    try:
        value = float(budget)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(source, budget, "a number of bytes > 0, e.g. 8e9")
    return int(value)


def check_output_grid(
    stop_time: float,
    output_interval: float,
    columns: int,
    start_time: float = 0.0,
    runs: int = 1,
    bytes_per_row: float | None = None,
    budget: float | None = None,
    what: str = "the result",
    names: tuple[str, str] = ("stop_time", "output_interval"),
) -> int:
    """The rows of a result sampled every ``output_interval`` over [start_time, stop_time] with
    ``columns`` columns (``runs`` of them), or ``OutputGridError`` before the run when the grid
    would not fit ``memory_budget(budget)``: one line naming rows, columns, bytes, the budget and
    the parameters (``names``: what the caller calls stop_time and output_interval).
    ``bytes_per_row`` defaults to 8 bytes a value (a float64 array)."""
    span = float(stop_time) - float(start_time)
    interval = float(output_interval)
    if not (math.isfinite(span) and span >= 0):
        raise ParameterError(names[0], stop_time, f"a finite number >= the start {start_time}")
    if not (math.isfinite(interval) and interval > 0):
        raise ParameterError(names[1], output_interval, "a finite number > 0")
    rows = math.floor(span / interval + 1e-9) + 1  # the last sample within rounding of the end
    per_row = 8.0 * columns if bytes_per_row is None else float(bytes_per_row)
    nbytes = int(rows * per_row * runs)
    limit = memory_budget(budget)
    if nbytes > limit:
        times = f" x {runs} runs" if runs != 1 else ""
        raise OutputGridError(
            f"{what} would take {nbytes:,} bytes ({nbytes / 2**30:.3g} GiB: {rows:,} rows x "
            f"{columns} columns{times}, {names[0]} = {stop_time:g} s, {names[1]} = "
            f"{output_interval:g} s), over the memory budget of {limit:,} bytes "
            f"({limit / 2**30:.3g} GiB): raise {names[1]}, shorten {names[0]}, or raise the "
            "budget (memory_budget=, NHFMU_MEMORY_BUDGET)",
            rows,
            columns,
            nbytes,
            limit,
        )
    return rows


def check_fmpy_grid(fmu_path, options: Mapping, runs: int = 1, budget=None) -> None:
    """``check_output_grid`` for ``fmpy.simulate_fmu(fmu_path, **options)``: time and the
    recorded outputs (``output``, or every output variable) at every ``output_interval`` in fmpy's
    recorder (``FMPY_ROW_BYTES`` + ``FMPY_VALUE_BYTES`` a value). Without an ``output_interval``
    fmpy picks one of at most 1000 rows: nothing to check."""
    interval = options.get("output_interval")
    if interval is None:
        return
    md = options.get("model_description") or model_description(fmu_path)
    stop = options.get("stop_time")
    if stop is None:
        experiment = md.defaultExperiment
        stop = experiment.stopTime if experiment is not None and experiment.stopTime else 1.0
    start = options.get("start_time") or 0.0
    output = options.get("output")
    count = (
        len(output)
        if output is not None
        else sum(v.causality == "output" for v in md.modelVariables)
    )
    columns = 1 + count
    check_output_grid(
        float(stop),
        float(interval),
        columns,
        start_time=float(start),
        runs=runs,
        bytes_per_row=FMPY_ROW_BYTES + FMPY_VALUE_BYTES * columns,
        budget=budget,
        what="fmpy's result" if runs == 1 else "fmpy's results",
    )


def check_fmu(fmu_path) -> None:
    """Raise ``InvalidFmuError`` unless ``fmu_path`` is a zip archive whose every member passes
    its CRC check and which holds a modelDescription.xml (a missing file stays an OSError)."""
    try:
        with zipfile.ZipFile(fmu_path) as archive:
            damaged = archive.testzip()
            names = set(archive.namelist())
    except (zipfile.BadZipFile, EOFError, zlib.error, NotImplementedError) as exc:
        raise InvalidFmuError(fmu_path, str(exc) or type(exc).__name__) from None
    if damaged is not None:
        raise InvalidFmuError(fmu_path, f"{damaged} fails its CRC check")
    if "modelDescription.xml" not in names:
        raise InvalidFmuError(fmu_path, "no modelDescription.xml")


def check_runnable_fmu(fmu_path) -> None:
    """``check_fmu``, and raise ``InvalidFmuError`` unless the modelDescription parses, names a
    co-simulation model identifier, and the archive holds that identifier's binary for this
    platform (FMI 2.0: ``binaries/linux64/{id}.so``, FMI 3.0: ``binaries/x86_64-linux/{id}.so``),
    not empty: the FMU can run here."""
    from xml.etree import ElementTree as ET

    import fmpy

    check_fmu(fmu_path)
    with zipfile.ZipFile(fmu_path) as archive:
        try:
            root = ET.fromstring(archive.read("modelDescription.xml"))
        except ET.ParseError as exc:
            raise InvalidFmuError(fmu_path, f"modelDescription.xml does not parse: {exc}") from None
        cosim = root.find("CoSimulation")
        identifier = None if cosim is None else cosim.get("modelIdentifier")
        if not identifier:
            raise InvalidFmuError(fmu_path, "its modelDescription names no co-simulation model")
        platform = (
            fmpy.platform_tuple if root.get("fmiVersion", "").startswith("3") else fmpy.platform
        )
        binary = f"binaries/{platform}/{identifier}{fmpy.sharedLibraryExtension}"
        try:
            size = archive.getinfo(binary).file_size
        except KeyError:
            size = None
    if not size:
        state = "missing" if size is None else "empty"
        raise InvalidFmuError(fmu_path, f"no binary for this platform ({binary} {state})")


def unzipped(fmu_path) -> str:
    """The folder this process extracted ``fmu_path`` into (extracted on the first call, and
    again only when the file changes; removed at exit; none left behind when it fails)."""
    from fmpy import extract

    key = _file_key(fmu_path)
    folder = _EXTRACTED.get(key)
    if folder is None:
        check_fmu(key[0])
        folder = tempfile.mkdtemp(prefix="nhfmu_fmu_")
        try:
            extract(key[0], unzipdir=folder)
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        _EXTRACTED[key] = folder
    return folder


def model_description(fmu_path):
    """fmpy's model description of ``fmu_path``, read on the first call (again only when the file
    changes)."""
    from fmpy import read_model_description

    key = _file_key(fmu_path)
    md = _DESCRIPTIONS.get(key)
    if md is None:
        check_fmu(key[0])
        try:
            md = read_model_description(key[0])
        except Exception as exc:  # fmpy's reader: any malformed XML or schema
            raise InvalidFmuError(key[0], f"{type(exc).__name__}: {exc}") from None
        _DESCRIPTIONS[key] = md
    return md


def set_values(fmu, variables: Mapping, values: Mapping[str, float | int]) -> None:
    """Set {name: value} on an fmpy FMU2 instance by the ``variables`` ({name: ScalarVariable}) of
    its model description: Real and Integer variables, each type in one call."""
    reals = [
        (variables[k].valueReference, float(v))
        for k, v in values.items()
        if variables[k].type == "Real"
    ]
    ints = [
        (variables[k].valueReference, int(v))
        for k, v in values.items()
        if variables[k].type == "Integer"
    ]
    if reals:
        fmu.setReal([r for r, _ in reals], [v for _, v in reals])
    if ints:
        fmu.setInteger([r for r, _ in ints], [v for _, v in ints])


class FmuInstance:
    """One co-simulation instance of an FMU, driven through fmpy.

    ``fmu_path``: the .fmu file; ``name``: the instance name; ``logging``: the FMU's debug logging
    (messages with status fmi2OK); messages of any other status are always collected in
    ``messages`` as (status, category, text)."""

    def __init__(self, fmu_path, name: str = "instance", logging: bool = False):
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self.path = str(fmu_path)
        self.md = model_description(self.path)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.vr = {name: v.valueReference for name, v in self.variables.items()}
        self.messages: list[tuple[int, str, str]] = []

        def log(env, instance, status, category, message):
            self.messages.append(
                (int(status), (category or b"").decode(), (message or b"").decode())
            )

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        self._callbacks = (
            callbacks  # the FMU keeps pointers into it: it lives as long as the instance
        )
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=unzipped(self.path),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self._call(
            "fmi2Instantiate", lambda: self.fmu.instantiate(callbacks=callbacks, loggingOn=logging)
        )
        self.time = 0.0
        self.initialized = False
        self.closed = False

    # --- calls and their status ---------------------------------------------------------------
    def _call(self, what: str, call):
        """Run ``call``; a status other than fmi2OK (an fmpy exception, or a status returned)
        raises FmuError with the messages logged during it."""
        from fmpy.fmi1 import FMICallException

        mark = len(self.messages)
        try:
            status = call()
        except FMICallException as exc:
            status = exc.status
        except Exception as exc:  # fmpy's "Failed to instantiate model"
            raise FmuError(f"{what} failed for {self.path}: {exc}{self._log_since(mark)}") from None
        if isinstance(status, int) and status != 0:
            label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
            raise FmuError(
                f"{what} returned fmi2{label}{self._log_since(mark)}",
                status,
                tuple(m for _, _, m in self.messages[mark:]),
            )
        return status

    def _log_since(self, mark: int) -> str:
        lines = [m for _, _, m in self.messages[mark:]]
        return (": " + " | ".join(lines)) if lines else " (the FMU logged nothing)"

    def text(self) -> str:
        """Every message collected so far, one a line."""
        return "\n".join(m for _, _, m in self.messages)

    # --- values -------------------------------------------------------------------------------
    def set(self, values: Mapping[str, float | int]) -> None:
        """Set variables by name (Real or Integer by their declared type)."""
        unknown = [k for k in values if k not in self.variables]
        if unknown:
            raise FmuError(f"{self.path} has no variable {', '.join(unknown)}")
        self._call("fmi2Set", lambda: set_values(self.fmu, self.variables, values))

    def get(self, names: Iterable[str]) -> np.ndarray:
        """The Real variables ``names`` (a list) as an array."""
        vrs = [self.vr[n] for n in names]
        return np.array(self._call("fmi2GetReal", lambda: self.fmu.getReal(vrs)), dtype=float)

    def get_integer(self, names: Iterable[str]) -> list[int]:
        """The Integer variables ``names`` (a list)."""
        vrs = [self.vr[n] for n in names]
        return list(self._call("fmi2GetInteger", lambda: self.fmu.getInteger(vrs)))

    # --- life cycle ---------------------------------------------------------------------------
    def initialize(
        self,
        start: Mapping[str, float | int] | None = None,
        t0: float = 0.0,
        tolerance: float | None = None,
    ) -> FmuInstance:
        """Set the start values, set up the experiment at t0 and initialize (after a run: reset
        first)."""
        if self.initialized:
            self.reset()
        if start:
            self.set(start)
        self._call(
            "fmi2SetupExperiment",
            lambda: self.fmu.setupExperiment(tolerance=tolerance, startTime=t0),
        )
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)
        self.time = float(t0)
        self.initialized = True
        return self

    def reset(self) -> None:
        """fmi2Reset: back to the instantiated state, start values restored."""
        self._call("fmi2Reset", self.fmu.reset)
        self.initialized = False
        self.time = 0.0

    def step(self, h: float) -> None:
        """One communication step of size h from the current time."""
        from fmpy.fmi2 import fmi2True

        self._call(
            f"fmi2DoStep(t = {self.time:.9g} s, h = {h:g} s)",
            lambda: self.fmu.fmi2DoStep(self.fmu.component, self.time, h, fmi2True),
        )
        self.time += h

    def get_state(self):
        """A snapshot (the FMU's state and the communication time)."""
        return self._call("fmi2GetFMUstate", self.fmu.getFMUstate), self.time

    def set_state(self, snapshot) -> None:
        """Restore a snapshot of ``get_state`` (the FMU's state and the time)."""
        self._call("fmi2SetFMUstate", lambda: self.fmu.setFMUstate(snapshot[0]))
        self.time = snapshot[1]

    def free_state(self, snapshot) -> None:
        """Free the FMU state of a snapshot of ``get_state``."""
        self._call("fmi2FreeFMUstate", lambda: self.fmu.freeFMUstate(snapshot[0]))

    def close(self) -> None:
        """Terminate (when initialized) and free the instance; the FMU's binary stays loaded for
        the next instance of this process."""
        if self.closed:
            return
        self.closed = True
        try:
            if self.initialized:
                self._call("fmi2Terminate", self.fmu.terminate)
        finally:
            self.fmu.fmi2FreeInstance(self.fmu.component)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class ColumnInstance(FmuInstance):
    """An instance of the NonholonomicColumn FMU for the parameters ``params``: ``start`` puts it
    in a state [theta, X, omega] with inputs u = [torque[1..N], F_in]; ``state`` reads it back."""

    def __init__(self, fmu_path, params: Parameters, rtol: float = 1e-12, name: str = "column"):
        super().__init__(fmu_path, name=name)
        self.params = params
        self.rtol = float(rtol)
        built_for = self.variables.get("N")
        if built_for is not None and int(built_for.start) != params.N:
            self.close()
            raise FmuError(
                f"{self.path} is built for N = {built_for.start}, "
                f"the parameters have N = {params.N}"
            )
        N = params.N
        self.state_names = (
            [f"theta[{i}]" for i in range(1, N + 1)]
            + ["X"]
            + [f"omega[{i}]" for i in range(1, N + 1)]
        )
        self.input_names = [f"torque[{i}]" for i in range(1, N + 1)] + ["F_in"]

    def start(self, theta=None, omega=None, X: float = 0.0, inputs=None) -> ColumnInstance:
        """(Re)initialize at time 0 in the state [theta, X, omega] (default: at rest, straight) with
        the inputs u = [torque[1..N], F_in] (default 0)."""
        N = self.params.N
        theta = np.zeros(N) if theta is None else np.broadcast_to(np.asarray(theta, float), (N,))
        omega = np.zeros(N) if omega is None else np.broadcast_to(np.asarray(omega, float), (N,))
        values = self.params.coded()
        values.update({f"theta_start[{i}]": theta[i - 1] for i in range(1, N + 1)})
        values.update({f"omega_start[{i}]": omega[i - 1] for i in range(1, N + 1)})
        values.update(X_start=X, rtol=self.rtol)
        u = np.zeros(N + 1) if inputs is None else np.asarray(inputs, float)
        values.update(dict(zip(self.input_names, u, strict=False)))
        return self.initialize(values)

    def set_inputs(self, u) -> None:
        """Set u = [torque[1..N], F_in] for the next step."""
        self.set(dict(zip(self.input_names, (float(v) for v in u), strict=False)))

    def state(self) -> np.ndarray:
        """[theta, X, omega] read from the outputs."""
        return self.get(self.state_names)


__all__ = [
    "ColumnInstance",
    "FmuInstance",
    "DEFAULT_MEMORY_BUDGET",
    "check_fmpy_grid",
    "check_fmu",
    "check_output_grid",
    "check_runnable_fmu",
    "model_description",
    "memory_budget",
    "set_values",
    "unzipped",
]
