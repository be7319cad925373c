"""What every figure is made of: its tasks (pure computations, mapped over a dask cluster), and
its rendering (the PNG, the CSV of its data, its headline numbers beside the paper's). It draws
with ``nhfmu.scenarios.plotting``'s ``figure`` and ``save``, as the scenarios do."""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..scenarios.plotting import blank, close, figure, save


@dataclass(frozen=True)
class Settings:
    """How a run of the figures goes: ``quick`` (coarser grids, shorter runs: the tests' version)
    and the folder of the FMUs the co-simulations use (absolute, as the workers see it)."""

    quick: bool = False
    fmu_dir: str | None = None


@dataclass(frozen=True)
class Task:
    """One pure computation of a figure: ``function(*args, **kwargs)``, a module-level function
    (so that it pickles to a worker). ``cost`` (rough seconds) orders the submission."""

    key: str
    function: Callable[..., Any]
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    cost: float = 1.0

    def run(self):
        """The computation, here."""
        return self.function(*self.args, **self.kwargs)


def decimals_of(text: str) -> int:
    """Decimal places of a number as printed: '76.2073' -> 4, '46.4' -> 1, '22' -> 0."""
    mantissa = text.strip().lstrip("+-").split("e")[0]
    return len(mantissa.split(".")[1]) if "." in mantissa else 0


@dataclass(frozen=True)
class Number:
    """A headline number of a figure: ours (``value``, shown with ``decimals``) beside the paper's
    (``paper`` as printed there, None where it prints none). ``paper_value`` is what ``paper``
    compares with when it is a phrase rather than a number."""

    quantity: str
    value: float | int | str
    paper: str | None = None
    decimals: int = 6
    note: str = ""
    paper_value: float | None = None

    @property
    def shown(self) -> str:
        """Ours as the tables print it."""
        if isinstance(self.value, str):
            return self.value
        if isinstance(self.value, int):
            return str(self.value)
        return f"{self.value:.{self.decimals}f}"

    @property
    def reference(self) -> float | None:
        """The paper's number, if it prints one."""
        if self.paper_value is not None:
            return self.paper_value
        try:
            return float(self.paper) if self.paper is not None else None
        except ValueError:
            return None

    @property
    def agrees(self) -> bool | None:
        """Whether ours rounds to the paper's number at the digits it prints (None: nothing to
        compare)."""
        ref = self.reference
        if ref is None or isinstance(self.value, str):
            return None
        places = decimals_of(self.paper) if self.paper_value is None else self.decimals
        return abs(float(self.value) - ref) <= 0.5 * 10.0**-places * (1 + 1e-9)

    @property
    def agreement(self) -> str:
        """'to the digits printed', or the relative difference, and the note."""
        ok = self.agrees
        if ok is None:
            text = ""
        elif ok:
            text = "agrees" if isinstance(self.value, int) else "to the digits printed"
        else:
            ref = self.reference
            text = f"{100 * (float(self.value) - ref) / abs(ref):+.2f} %" if ref else "differs"
        return "; ".join(t for t in (text, self.note) if t)


@dataclass
class Rendered:
    """What a figure wrote: its pictures, its data files, its numbers and its caption (and the
    results of its tasks, for a caller that wants the data itself)."""

    number: int
    title: str
    caption: str
    pngs: list[Path]
    csvs: list[Path]
    numbers: list[Number]
    results: dict = field(default_factory=dict)  # its tasks' results, by key


@dataclass(frozen=True)
class Figure:
    """A result figure of the paper: ``tasks(settings)`` lists its computations, ``render(results,
    settings, out)`` (results by task key) draws and writes it."""

    number: int
    name: str  # what --only takes besides the number
    title: str
    tasks: Callable[[Settings], list[Task]]
    render: Callable[[dict, Settings, Path], Rendered]
    fmus: tuple[int, ...] = ()  # N of the column FMUs its co-simulations run


# --- output helpers -------------------------------------------------------------------------------
def write_table(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Path:
    """A CSV with a header; floats with 10 significant digits (a negative zero written 0)."""

    def cell(v):
        if isinstance(v, float):
            return "nan" if math.isnan(v) else f"{v + 0.0:.10g}"  # -0.0 + 0.0 is 0.0
        return v

    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows([cell(v) for v in row] for row in rows)
    return path


__all__ = [
    "Figure",
    "Number",
    "Rendered",
    "Settings",
    "Task",
    "blank",
    "close",
    "decimals_of",
    "figure",
    "save",
    "write_table",
]
