"""Files of the linearized column: A, B, C, D with the signal names, the equilibrium and the
parameters.

python-control has no file format of its own and its StateSpace does not pickle, hence
``save_statespace`` / ``load_statespace`` for ``.npz``, ``.mat`` (scipy.io, MATLAB 5) and ``.json``;
``export_cli`` is ``nhfmu statespace``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..analysis.equilibria import Equilibrium
from ..analysis.equilibria import equilibrium as _equilibrium
from ..errors import ParameterError
from ..physics.parameters import SPECS, Parameters
from .statespace import linearization

FORMAT = "nhfmu-statespace"
FORMAT_VERSION = 1
SUFFIXES = (".npz", ".mat", ".json")


def _labels(sys, kind: str) -> list[str]:
    return list(getattr(sys, f"{kind}_labels"))


def _payload(sys, params: Parameters, equilibrium: Equilibrium | None) -> dict:
    if equilibrium is None:
        equilibrium = _equilibrium(params)
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "name": str(sys.name),
        "A": np.asarray(sys.A, float),
        "B": np.asarray(sys.B, float),
        "C": np.asarray(sys.C, float),
        "D": np.asarray(sys.D, float),
        "states": _labels(sys, "state"),
        "inputs": _labels(sys, "input"),
        "outputs": _labels(sys, "output"),
        "equilibrium_q": np.asarray(equilibrium.q, float),
        "equilibrium_p": float(equilibrium.p),
        "parameters": params.flat(),
    }


def _mat_field(name: str) -> str:
    return name.replace("[", "_").replace("]", "")


def save_statespace(sys, path, params: Parameters, equilibrium: Equilibrium | None = None) -> Path:
    """Write A, B, C, D, the signal names, the equilibrium (q0 = [theta0, X0], p0) and the
    parameters (``Parameters.flat()``) to ``path``; the format follows the suffix: ``.npz``,
    ``.mat`` (MATLAB 5, scipy.io.savemat) or ``.json``. Returns the path."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ParameterError("path", str(path), f"a file name ending in {', '.join(SUFFIXES)}")
    data = _payload(sys, params, equilibrium)
    params_json = json.dumps(data["parameters"])
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".json":
        out = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in data.items()}
        out["shape"] = {k: list(np.shape(data[k])) for k in "ABCD"}  # keeps empty matrices' shapes
        path.write_text(json.dumps(out, indent=1) + "\n")
    elif suffix == ".npz":
        arrays = {k: data[k] for k in ("A", "B", "C", "D", "equilibrium_q")}
        arrays.update({k: np.array(data[k], dtype=str) for k in ("states", "inputs", "outputs")})
        with open(path, "wb") as fh:
            np.savez(
                fh,
                format=np.array(FORMAT),
                format_version=np.array(FORMAT_VERSION),
                name=np.array(data["name"]),
                equilibrium_p=np.array(data["equilibrium_p"]),
                parameters=np.array(params_json),
                **arrays,
            )
    else:
        from scipy.io import savemat

        cell = lambda names: np.array(list(names), dtype=object).reshape(-1, 1)  # noqa: E731
        struct = {
            _mat_field(k): (v if isinstance(v, str) else float(v))
            for k, v in data["parameters"].items()
        }
        mdict = {k: data[k] for k in ("A", "B", "C", "D")}
        mdict.update(
            format=FORMAT,
            format_version=float(FORMAT_VERSION),
            name=data["name"],
            states=cell(data["states"]),
            inputs=cell(data["inputs"]),
            outputs=cell(data["outputs"]),
            equilibrium_q=data["equilibrium_q"].reshape(-1, 1),
            equilibrium_p=data["equilibrium_p"],
            parameters=struct,
            parameters_json=params_json,
        )
        # an open file: given a path it cannot open, savemat raises an OSError without the path
        with open(path, "wb") as fh:
            savemat(fh, mdict, do_compression=False, oned_as="column")
    return path


def _str_list(value) -> list[str]:
    arr = np.asarray(value, dtype=object).ravel()
    out = []
    for item in arr:
        while isinstance(item, np.ndarray):
            item = item.ravel()[0] if item.size else ""
        out.append(str(item))
    return out


def _as_matrix(value, shape) -> np.ndarray:
    return np.asarray(value, dtype=float).reshape(shape)


def _parameters_from_flat(flat: dict) -> Parameters:
    N = int(flat["N"])
    values = {"N": N}
    for spec in SPECS.values():
        if spec.name == "N":
            continue
        if spec.per_bar:  # a file from before J[i] existed has none: the default
            values[spec.name] = [
                flat.get(f"{spec.name}[{i}]", spec.default_for(N, i)) for i in range(1, N + 1)
            ]
        else:
            values[spec.name] = flat[spec.name]
    return Parameters(**values)


def load_statespace(path):
    """Read a file of ``save_statespace`` back: (StateSpace, metadata) with metadata keys
    ``parameters`` (a Parameters), ``equilibrium`` (an Equilibrium), ``name``,
    ``format_version``."""
    import control

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        raw = json.loads(path.read_text())
        shapes = raw["shape"]
        mats = {k: _as_matrix(raw[k], shapes[k]) for k in "ABCD"}
        names = {k: [str(s) for s in raw[k]] for k in ("states", "inputs", "outputs")}
        flat, name, version = raw["parameters"], raw["name"], raw["format_version"]
        fmt = raw.get("format")
        q0, p0 = np.asarray(raw["equilibrium_q"], float), float(raw["equilibrium_p"])
    elif suffix == ".npz":
        with np.load(path, allow_pickle=False) as raw:
            names = {k: [str(s) for s in raw[k].tolist()] for k in ("states", "inputs", "outputs")}
            mats = {k: np.array(raw[k], dtype=float) for k in "ABCD"}
            flat = json.loads(str(raw["parameters"]))
            name, version, fmt = str(raw["name"]), int(raw["format_version"]), str(raw["format"])
            q0, p0 = np.array(raw["equilibrium_q"], float), float(raw["equilibrium_p"])
    elif suffix == ".mat":
        from scipy.io import loadmat

        raw = loadmat(path, squeeze_me=False, chars_as_strings=True)
        names = {k: _str_list(raw[k]) for k in ("states", "inputs", "outputs")}
        nx, nu, ny = (len(names[k]) for k in ("states", "inputs", "outputs"))
        shapes = {"A": (nx, nx), "B": (nx, nu), "C": (ny, nx), "D": (ny, nu)}
        mats = {k: _as_matrix(raw[k], shapes[k]) for k in "ABCD"}
        flat = json.loads(_str_list(raw["parameters_json"])[0])
        name, fmt = _str_list(raw["name"])[0], _str_list(raw["format"])[0]
        version = int(np.asarray(raw["format_version"]).ravel()[0])
        q0, p0 = (
            np.asarray(raw["equilibrium_q"], float).ravel(),
            float(np.asarray(raw["equilibrium_p"]).ravel()[0]),
        )
    else:
        raise ParameterError("path", str(path), f"a file name ending in {', '.join(SUFFIXES)}")
    if fmt != FORMAT:
        raise ParameterError(
            "path", str(path), f"an nhfmu state-space file (format {FORMAT!r}, found {fmt!r})"
        )
    if int(version) > FORMAT_VERSION:
        raise ParameterError(
            "path",
            str(path),
            f"a state-space file of format version <= {FORMAT_VERSION} (this one has {version})",
        )
    sys = control.ss(
        mats["A"],
        mats["B"],
        mats["C"],
        mats["D"],
        states=names["states"],
        inputs=names["inputs"],
        outputs=names["outputs"],
        name=name,
    )
    meta = {
        "parameters": _parameters_from_flat(flat),
        "parameters_flat": flat,
        "equilibrium": Equilibrium(q0, p0),
        "name": name,
        "format_version": int(version),
    }
    return sys, meta


def export_cli(params: Parameters, out_path) -> Path:
    """``nhfmu statespace [--set NAME=VALUE]... --out FILE``: linearize at the case's equilibrium
    and write FILE (.npz, .mat or .json). Returns the path written."""
    out_path = Path(out_path)
    if out_path.suffix.lower() not in SUFFIXES:
        raise ParameterError("--out", str(out_path), f"a file name ending in {', '.join(SUFFIXES)}")
    lin = linearization(params)
    return save_statespace(lin.statespace(), out_path, params, lin.equilibrium)


__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "SUFFIXES",
    "export_cli",
    "load_statespace",
    "save_statespace",
]
