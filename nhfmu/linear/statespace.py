"""The linearized column at an equilibrium as a python-control ``StateSpace``, and its files.

At the equilibrium q0 = [theta0, X0] with reaction p0 (``nhfmu.stability.equilibrium``: the
straight column for beta0 = 0, the solved branch for beta0 != 0) the equations of motion
linearize to (the paper's Eq. ELlineqs, with the inputs)

    M qddot + C qdot + (K + p0 G) q + p w = B_q u,        w . qdot = 0,

with M, C, K, G, w the analytic matrices of ``nhfmu.stability.linear_model`` and B_q the
(constant) generalized input of ``Column.generalized_input``: u = [torque[1..N], F_in]. The
constraint gives Xdot = -(w_theta . omega) / w_X, i.e. qdot = T omega with T = [I; -w_theta^T / w_X],
and the bordered system [M w; w^T 0] [qddot; p] = [f; 0], f = B_q u - C T omega - (K + p0 G) q,
gives the accelerations and the first-order change p of the reaction.

States (the minimal set):

* ``theta[i], omega[i]`` (2N) when X is cyclic, i.e. it enters neither K + p0 G nor w: dead
  loading with the skate (any beta0) or with the violin bow at beta0 = 0. X is then an ignorable
  coordinate; dropping it also drops the trivial non-holonomic zero eigenvalue (motion along the
  manifold of equilibria, X0 arbitrary), so the 2N eigenvalues are exactly those of
  ``stability.linear_model(...).eigenvalues()``.
* ``theta[i], X, omega[i]`` (2N + 1) otherwise: spring loading (the spring K acts on X) and the
  violin bow with beta0 != 0 (w_N = (L - X) sin beta0 - ... depends on X). This system has the
  trivial eigenvalue 0: w . q is a constant of the linear motion and each value of it is a
  neighbouring equilibrium on the manifold of equilibria (Neimark & Fufaev; the paper, Sec. 4).
  The other 2N eigenvalues are the library's stability eigenvalues.

Inputs: ``torque[1..N]`` (torque[i] turns bar i against bar i-1, the block for i = 1) and
``F_in`` (a force on the block). Outputs: ``theta[i]``, ``omega[i]``, ``yL`` (the tip's transverse
position) and ``p`` (the first-order change of the reaction; it has a direct feedthrough D).
All signals are deviations from the equilibrium; the equilibrium values travel with the files.

python-control has no file format of its own and its StateSpace does not pickle, hence
``save_statespace`` / ``load_statespace`` for ``.npz``, ``.mat`` (scipy.io, MATLAB 5) and ``.json``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .model import Column, x_is_cyclic
from .parameters import SPECS, Parameters
from .stability import Equilibrium, equilibrium as _equilibrium, linear_model

FORMAT = "nhfmu-statespace"
FORMAT_VERSION = 1
SUFFIXES = (".npz", ".mat", ".json")


def signal_names(N: int, keep_X: bool) -> tuple[list[str], list[str], list[str]]:
    """(states, inputs, outputs) names, FMU-style."""
    theta = [f"theta[{i}]" for i in range(1, N + 1)]
    omega = [f"omega[{i}]" for i in range(1, N + 1)]
    states = theta + (["X"] if keep_X else []) + omega
    inputs = [f"torque[{i}]" for i in range(1, N + 1)] + ["F_in"]
    outputs = theta + omega + ["yL", "p"]
    return states, inputs, outputs


def default_name(params: Parameters) -> str:
    return f"NonholonomicColumn_N{params.N}_linear"


@dataclass(frozen=True)
class Linearization:
    """The matrices of the linearized column and where they were taken."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    params: Parameters
    equilibrium: Equilibrium
    keep_X: bool

    @property
    def output_offsets(self) -> np.ndarray:
        """The outputs' values at the equilibrium (theta0, 0, yL0, p0)."""
        N = self.params.N
        theta0 = self.equilibrium.q[:N]
        yL0 = float(np.asarray(self.params.l) @ np.sin(theta0))
        return np.concatenate([theta0, np.zeros(N), [yL0, self.equilibrium.p]])

    @property
    def state_offsets(self) -> np.ndarray:
        N = self.params.N
        q = self.equilibrium.q
        return np.concatenate([q[:N], q[N:] if self.keep_X else [], np.zeros(N)])

    def statespace(self, name: str | None = None):
        import control

        return control.ss(self.A, self.B, self.C, self.D, inputs=self.inputs, outputs=self.outputs,
                          states=self.states, name=name or default_name(self.params))


def input_matrix(column: Column) -> np.ndarray:
    """B_q: the generalized force of u = [torque[1..N], F_in] ((N+1) x (N+1))."""
    N = column.N
    Bq = np.zeros((N + 1, N + 1))
    for j in range(N):
        tau = np.zeros(N)
        tau[j] = 1.0
        Bq[:, j] = column.generalized_input(0.0, tau)
    Bq[:, N] = column.generalized_input(1.0, None)
    return Bq


def linearization(params: Parameters, equilibrium: Equilibrium | None = None, p: float | None = None,
                  keep_X: bool | None = None) -> Linearization:
    """The A, B, C, D of the column at ``equilibrium`` (default: ``stability.equilibrium(params)``).

    ``p`` overrides the reaction p0 (on the straight column with beta0 = 0 every p is an
    equilibrium, as in ``stability.linear_model``). ``keep_X`` forces (True) the 2N + 1 state set
    even where X is cyclic; by default X is kept only where it is not cyclic."""
    eq = equilibrium or _equilibrium(params)
    lin = linear_model(params, eq, p=p)
    p0 = lin.p
    if p is not None:
        eq = Equilibrium(np.asarray(eq.q, float).copy(), float(p0))
    column = Column(params)
    N = params.N
    cyclic = x_is_cyclic(params)
    keep = (not cyclic) if keep_X is None else bool(keep_X)
    if not keep and not cyclic:
        raise ValueError(f"X is not cyclic for {params.constraint} constraint, {params.loading} loading, "
                         f"beta0 = {params.beta0:g}: the state X cannot be removed")
    M, C, w = lin.M, lin.C, lin.w
    Kp = lin.K + p0 * lin.G
    if abs(w[N]) < 1e-9 * np.abs(w).max():
        raise ValueError("the constraint cannot be solved for Xdot at this equilibrium (w_X = 0)")
    T = np.vstack([np.eye(N), -w[None, :N] / w[N]])  # qdot = T omega
    bordered = np.zeros((N + 2, N + 2))
    bordered[: N + 1, : N + 1] = M
    bordered[: N + 1, N + 1] = bordered[N + 1, : N + 1] = w
    Z = np.linalg.solve(bordered, np.vstack([np.eye(N + 1), np.zeros((1, N + 1))]))
    P, r = Z[: N + 1], Z[N + 1]  # qddot = P f, p = r . f
    Bq = input_matrix(column)
    # f = Bq u - (C T) omega - Kp q  with q = [theta, X]
    n_pos = N + 1 if keep else N
    Fq = -Kp[:, :n_pos]  # f per position state
    Fw = -C @ T  # f per omega
    nx = n_pos + N
    A = np.zeros((nx, nx))
    A[:N, n_pos:] = np.eye(N)
    if keep:
        A[N, n_pos:] = T[N]
    A[n_pos:, :n_pos] = (P @ Fq)[:N]
    A[n_pos:, n_pos:] = (P @ Fw)[:N]
    B = np.zeros((nx, N + 1))
    B[n_pos:] = (P @ Bq)[:N]
    # outputs: theta, omega, yL, p
    ny = 2 * N + 2
    Cm = np.zeros((ny, nx))
    Cm[:N, :N] = np.eye(N)
    Cm[N: 2 * N, n_pos:] = np.eye(N)
    Cm[2 * N, :N] = np.asarray(params.l) * np.cos(eq.q[:N])
    Cm[2 * N + 1, :n_pos] = r @ Fq
    Cm[2 * N + 1, n_pos:] = r @ Fw
    D = np.zeros((ny, N + 1))
    D[2 * N + 1] = r @ Bq
    states, inputs, outputs = signal_names(N, keep)
    return Linearization(A, B, Cm, D, states, inputs, outputs, params,
                         Equilibrium(np.asarray(eq.q, float).copy(), float(eq.p)), keep)


def linearize(params: Parameters | None = None, equilibrium: Equilibrium | None = None, p: float | None = None,
              keep_X: bool | None = None, name: str | None = None):
    """The linearized column at its equilibrium as a ``control.StateSpace`` with named signals.

    ``params`` defaults to the headline case; see ``linearization`` for the other arguments and
    the module docstring for the states, inputs and outputs."""
    from .parameters import default_parameters

    params = default_parameters() if params is None else params
    return linearization(params, equilibrium, p=p, keep_X=keep_X).statespace(name)


# --- files ------------------------------------------------------------------------------------
def _labels(sys, kind: str) -> list[str]:
    return list(getattr(sys, f"{kind}_labels"))


def _payload(sys, params: Parameters, equilibrium: Equilibrium | None) -> dict:
    if equilibrium is None:
        equilibrium = _equilibrium(params)
    return {
        "format": FORMAT, "format_version": FORMAT_VERSION,
        "name": str(sys.name),
        "A": np.asarray(sys.A, float), "B": np.asarray(sys.B, float),
        "C": np.asarray(sys.C, float), "D": np.asarray(sys.D, float),
        "states": _labels(sys, "state"), "inputs": _labels(sys, "input"), "outputs": _labels(sys, "output"),
        "equilibrium_q": np.asarray(equilibrium.q, float), "equilibrium_p": float(equilibrium.p),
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
        raise ValueError(f"unknown state-space file type {path.suffix!r} of {str(path)!r}: "
                         f"use one of {', '.join(SUFFIXES)}")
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
            np.savez(fh, format=np.array(FORMAT), format_version=np.array(FORMAT_VERSION),
                     name=np.array(data["name"]), equilibrium_p=np.array(data["equilibrium_p"]),
                     parameters=np.array(params_json), **arrays)
    else:
        from scipy.io import savemat

        cell = lambda names: np.array(list(names), dtype=object).reshape(-1, 1)  # noqa: E731
        struct = {_mat_field(k): (v if isinstance(v, str) else float(v)) for k, v in data["parameters"].items()}
        mdict = {k: data[k] for k in ("A", "B", "C", "D")}
        mdict.update(format=FORMAT, format_version=float(FORMAT_VERSION), name=data["name"],
                     states=cell(data["states"]), inputs=cell(data["inputs"]), outputs=cell(data["outputs"]),
                     equilibrium_q=data["equilibrium_q"].reshape(-1, 1), equilibrium_p=data["equilibrium_p"],
                     parameters=struct, parameters_json=params_json)
        savemat(path, mdict, do_compression=False, oned_as="column")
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
        if spec.per_bar:
            values[spec.name] = [flat[f"{spec.name}[{i}]"] for i in range(1, N + 1)]
        else:
            values[spec.name] = flat[spec.name]
    return Parameters(**values)


def load_statespace(path):
    """Read a file of ``save_statespace`` back: (StateSpace, metadata) with metadata keys
    ``parameters`` (a Parameters), ``equilibrium`` (an Equilibrium), ``name``, ``format_version``."""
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
        q0, p0 = np.asarray(raw["equilibrium_q"], float).ravel(), float(np.asarray(raw["equilibrium_p"]).ravel()[0])
    else:
        raise ValueError(f"unknown state-space file type {path.suffix!r} of {str(path)!r}: "
                         f"use one of {', '.join(SUFFIXES)}")
    if fmt != FORMAT:
        raise ValueError(f"{path} is not an nhfmu state-space file (format {fmt!r})")
    if int(version) > FORMAT_VERSION:
        raise ValueError(f"{path} has format version {version}; this nhfmu reads up to {FORMAT_VERSION}")
    sys = control.ss(mats["A"], mats["B"], mats["C"], mats["D"], states=names["states"],
                     inputs=names["inputs"], outputs=names["outputs"], name=name)
    meta = {"parameters": _parameters_from_flat(flat), "parameters_flat": flat,
            "equilibrium": Equilibrium(q0, p0), "name": name, "format_version": int(version)}
    return sys, meta


def export_cli(params: Parameters, out_path) -> Path:
    """``nhfmu statespace [--set NAME=VALUE]... --out FILE``: linearize at the case's equilibrium and
    write FILE (.npz, .mat or .json). Returns the path written."""
    from .parameters import ParameterError

    out_path = Path(out_path)
    if out_path.suffix.lower() not in SUFFIXES:
        raise ParameterError("--out", str(out_path), f"a file name ending in {', '.join(SUFFIXES)}")
    lin = linearization(params)
    return save_statespace(lin.statespace(), out_path, params, lin.equilibrium)


# --- checks against the co-simulation FMU (fmpy is imported only here) ------------------------
def set_fmu_values(fmu, vr: dict, types: dict, values: dict) -> None:
    """Set {name: value} on an fmpy FMU2 instance: Real and Integer variables, by the value
    references ``vr`` and the types ``types`` ({name: 'Real' | 'Integer' | ...}) of its model description."""
    reals = [(vr[k], float(v)) for k, v in values.items() if types[k] == "Real"]
    ints = [(vr[k], int(v)) for k, v in values.items() if types[k] == "Integer"]
    if reals:
        fmu.setReal([r for r, _ in reals], [v for _, v in reals])
    if ints:
        fmu.setInteger([r for r, _ in ints], [v for _, v in ints])


class FmuColumn:
    """One instance of the NonholonomicColumn FMU driven through fmpy, for the checks below and the
    co-simulation scripts: ``initialize`` (re)starts it at a state (fmi2Reset between runs), ``step``
    advances one communication step, ``get_state``/``set_state`` use the FMU's own state snapshot."""

    def __init__(self, fmu_path, params: Parameters, rtol: float = 1e-12, unzipdir=None, name: str = "column"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.path = str(fmu_path)
        self.params = params
        self.md = read_model_description(self.path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        nbars = [v.start for v in self.md.modelVariables if v.name == "N"]
        if nbars and int(nbars[0]) != params.N:
            raise ValueError(f"{self.path} is built for N = {nbars[0]}, the parameters have N = {params.N}")
        self.unzipdir = extract(self.path, unzipdir=unzipdir)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.rtol = float(rtol)
        self.initialized = False
        self.time = 0.0
        N = params.N
        self.state_names = ([f"theta[{i}]" for i in range(1, N + 1)] + ["X"]
                            + [f"omega[{i}]" for i in range(1, N + 1)])
        self.input_names = [f"torque[{i}]" for i in range(1, N + 1)] + ["F_in"]
        self._state_vrs = [self.vr[n] for n in self.state_names]
        self._input_vrs = [self.vr[n] for n in self.input_names]

    def _set(self, values: dict):
        set_fmu_values(self.fmu, self.vr, self.types, values)

    def parameter_values(self) -> dict:
        from .parameters import CONSTRAINTS, LOADINGS

        out = {}
        for key, value in self.params.flat().items():
            if key == "N" or key not in self.vr:
                continue
            if key == "constraint":
                value = CONSTRAINTS.index(value) + 1
            elif key == "loading":
                value = LOADINGS.index(value) + 1
            out[key] = value
        return out

    def initialize(self, theta=None, omega=None, X: float = 0.0, inputs=None):
        """(Re)initialize at time 0 in the state [theta, X, omega] (default: at rest, straight) with
        the inputs u = [torque[1..N], F_in] (default 0)."""
        N = self.params.N
        if self.initialized:
            self.fmu.reset()
        theta = np.zeros(N) if theta is None else np.broadcast_to(np.asarray(theta, float), (N,))
        omega = np.zeros(N) if omega is None else np.broadcast_to(np.asarray(omega, float), (N,))
        values = self.parameter_values()
        values.update({f"theta_start[{i}]": theta[i - 1] for i in range(1, N + 1)})
        values.update({f"omega_start[{i}]": omega[i - 1] for i in range(1, N + 1)})
        values.update(X_start=X, rtol=self.rtol)
        u = np.zeros(N + 1) if inputs is None else np.asarray(inputs, float)
        values.update(dict(zip(self.input_names, u)))
        self._set(values)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.initialized = True
        self.time = 0.0

    def set_inputs(self, u):
        self.fmu.setReal(self._input_vrs, [float(v) for v in u])

    def set_input(self, name: str, value: float):
        self.fmu.setReal([self.vr[name]], [float(value)])

    def step(self, h: float):
        status = self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        if status not in (None, 0):
            raise RuntimeError(f"doStep failed at t = {self.time} (status {status})")
        self.time += h

    def state(self) -> np.ndarray:
        """[theta, X, omega] read from the outputs."""
        return np.array(self.fmu.getReal(self._state_vrs))

    def get(self, names) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def get_state(self):
        return self.fmu.getFMUstate(), self.time

    def set_state(self, snapshot):
        self.fmu.setFMUstate(snapshot[0])
        self.time = snapshot[1]

    def free_state(self, snapshot):
        self.fmu.freeFMUstate(snapshot[0])

    def close(self):
        import shutil

        try:
            if self.initialized:
                self.fmu.terminate()
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self.unzipdir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def fmu_jacobian(fmu, params: Parameters, keep_X: bool | None = None, h: float = 0.05, eps: float = 1e-5,
                 eps_u: float = 1e-4, equilibrium: Equilibrium | None = None):
    """(A, B) of the FMU itself by central finite differences around the equilibrium.

    ``fmu`` is an ``FmuColumn`` or an FMU path. Each column perturbs one state (through the FMU's
    start values, re-initialized with fmi2Reset) or one input (the equilibrium restored with
    fmi2SetFMUstate, the input set, one step) by +-eps and takes one communication step h; the
    central differences give the Jacobian of the step map, exp(h [A B; 0 0]) for the FMU's
    zero-order-hold inputs, and the matrix logarithm / h recovers [A B] with no O(h) error.
    The states are those of ``linearization(params, keep_X=keep_X)``."""
    from scipy.linalg import logm

    own = not isinstance(fmu, FmuColumn)
    runner = FmuColumn(fmu, params) if own else fmu
    try:
        N = params.N
        eq = equilibrium or _equilibrium(params)
        keep = (not x_is_cyclic(params)) if keep_X is None else bool(keep_X)
        idx = list(range(N)) + ([N] if keep else []) + list(range(N + 1, 2 * N + 1))
        nx, nu = len(idx), N + 1
        y0 = np.concatenate([eq.q, np.zeros(N)])

        def run(y, u=None):
            runner.initialize(theta=y[:N], omega=y[N + 1:], X=y[N], inputs=u)
            runner.step(h)
            return runner.state()[idx]

        Phi = np.zeros((nx + nu, nx + nu))
        for k, j in enumerate(idx):
            e = np.zeros(2 * N + 1)
            e[j] = eps
            Phi[:nx, k] = (run(y0 + e) - run(y0 - e)) / (2 * eps)
        runner.initialize(theta=y0[:N], omega=y0[N + 1:], X=y0[N])
        snap = runner.get_state()
        try:
            for j in range(nu):
                cols = []
                for sign in (1.0, -1.0):
                    runner.set_state(snap)
                    u = np.zeros(nu)
                    u[j] = sign * eps_u
                    runner.set_inputs(u)
                    runner.step(h)
                    cols.append(runner.state()[idx])
                Phi[:nx, nx + j] = (cols[0] - cols[1]) / (2 * eps_u)
        finally:
            runner.free_state(snap)
        Phi[nx:, nx:] = np.eye(nu)
        L = np.real(logm(Phi)) / h
        return L[:nx, :nx], L[:nx, nx:]
    finally:
        if own:
            runner.close()


def fmu_frequency_response(fmu, params: Parameters, omegas, input: str = "torque[1]", output: str | None = None,
                           amplitude: float = 1e-3, settle: float = 35.0, fit: float = 10.0, samples: int = 64):
    """The frequency response input -> output identified from small-amplitude co-simulation of the FMU.

    For each omega the FMU starts at rest at the (stable) equilibrium and is driven by
    u_k = amplitude sin(omega t_k), held over each communication step h = T / ``samples``
    (T = 2 pi / omega); after ``settle`` seconds (whole periods) the output samples over
    ``fit`` seconds (whole periods, at least one) give the complex amplitude Y of the fundamental
    (a DFT bin). The response is Y / (U ZOH(j omega)) with U = -j amplitude and
    ZOH(j omega) = (1 - exp(-j omega h)) / (j omega h) the zero-order hold's fundamental, so it
    is comparable with G(j omega) of the continuous linear system. Returns complex values, and
    output defaults to theta[N]. Outputs are taken as deviations from their equilibrium values."""
    output = output or f"theta[{params.N}]"
    own = not isinstance(fmu, FmuColumn)
    runner = FmuColumn(fmu, params, rtol=1e-10) if own else fmu
    try:
        eq = _equilibrium(params)
        N = params.N
        out = []
        for w in np.atleast_1d(np.asarray(omegas, float)):
            T = 2 * np.pi / w
            h = T / samples
            n_settle = int(np.ceil(settle / T)) * samples
            n_fit = max(1, int(np.ceil(fit / T))) * samples
            runner.initialize(theta=eq.q[:N], omega=np.zeros(N), X=eq.q[N])
            y_ref = runner.get([output])[0]
            ys = np.empty(n_settle + n_fit)
            for k in range(n_settle + n_fit):
                ys[k] = runner.get([output])[0] - y_ref
                runner.set_input(input, amplitude * np.sin(w * k * h))
                runner.step(h)
            k = np.arange(n_settle, n_settle + n_fit)
            Y = 2.0 / n_fit * np.sum(ys[n_settle:] * np.exp(-1j * w * k * h))
            zoh = (1 - np.exp(-1j * w * h)) / (1j * w * h)
            out.append(Y / (-1j * amplitude * zoh))
        return np.array(out)
    finally:
        if own:
            runner.close()


__all__ = ["Linearization", "linearization", "linearize", "save_statespace", "load_statespace", "export_cli",
           "x_is_cyclic", "signal_names", "input_matrix", "FmuColumn", "fmu_jacobian",
           "fmu_frequency_response"]
