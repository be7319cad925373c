"""Where the scenarios write, and their CSV files."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

#: where the scenarios write their CSV and PNG files (relative to the working folder)
DEFAULT_OUT = Path("cosim") / "output"


def out_dir(out) -> Path:
    """The output folder ``out`` (default DEFAULT_OUT), created if needed."""
    path = Path(out) if out is not None else DEFAULT_OUT
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_csv(path: Path, columns: dict) -> Path:
    """Columns {name: array} of equal length (a negative zero written 0)."""
    names = list(columns)
    rows = np.column_stack([np.asarray(columns[n], float) for n in names]) + 0.0
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        w.writerows([f"{v:.10g}" for v in row] for row in rows)
    return path


def run_columns(res: dict, outputs, lead=("time",), every: int = 1, **extra) -> dict:
    """The columns ``lead`` + ``outputs`` of a run {name: array}, then ``extra`` columns; every
    ``every``-th row."""
    columns = dict({k: res[k] for k in [*lead, *outputs]}, **extra)
    return {k: np.asarray(v)[::every] for k, v in columns.items()}


__all__ = ["DEFAULT_OUT", "out_dir", "run_columns", "write_csv"]
