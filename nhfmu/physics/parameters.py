"""The single description of every parameter of the column.

The library, the command line, the FMU's modelDescription and the documentation's tables all read
``PARAMETER_SPECS``; nothing else lists names, units, ranges or defaults.

Defaults are the paper's headline case with L = 1 m, M = 1 kg and k = k_2 = 1 N m/rad, so
dimensional and dimensionless numbers coincide: xi = [d~, M~_L, I~_rL, k~_1] = [1/2, 15, 15, 50],
c~_i = 1.5, skate, beta0 = 0, dead load F = 1.1 x 76.33797 N. For other N the same groups hold
on uniform bars, with two changes: the dead load is 1.1 x the flutter load of that column
(``default_load``), and for N >= 3 the damping is external, c~_e = 1.5, instead of in the hinges
(c~_i = 0): the hinge damping of the headline case makes the zig-zag modes of a chain of short,
light bars overdamped and stiff (rates of -490 1/s for N = 3, -45 000 1/s for N = 6), which the
FMU's explicit integrator crosses only in tiny steps (200 s of N = 5 took 5 minutes).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..errors import ParameterError

HEADLINE_K1 = 50.0
#: The flutter load of the default column of N bars (the headline groups on uniform bars, L = 1 m,
#: M = 1 kg, k = [k~_1, 1, ..., 1], skate; c~_i = 1.5 for N = 2, c~_e = 1.5 for N >= 3), to 7
#: digits, from nhfmu.analysis.stability.critical_loads (tests/physics/test_parameters.py checks
#: every entry). N = 2 is the paper's headline case (Sec. 5.2: F_cr ~ 76.338). None of these
#: columns diverges first: the divergence load is 1.4 (N = 2) to 4.4 (N = 12) times the flutter
#: load.
DEFAULT_FLUTTER_LOADS = {
    2: 76.33797,
    3: 3.937921,
    4: 2.335998,
    5: 1.630083,
    6: 1.243399,
    7: 1.001936,
    8: 0.8376809,
    9: 0.7190500,
    10: 0.6295071,
    11: 0.5595992,
    12: 0.5035473,
}
#: the default dead load over the column's flutter load: a stable limit cycle just past the Hopf
#: point (the paper's Fig. 12 for N = 2)
DEFAULT_LOAD_FACTOR = 1.1


def default_flutter_load(N: int) -> float | None:
    """The flutter load of the default column of N bars: the table above, beyond it the trend
    of its last two entries (N F_cr linear in 1/N: within 3 % of the true value up to N = 100,
    tested); None for one bar, which never flutters (nor diverges)."""
    if N in DEFAULT_FLUTTER_LOADS:
        return DEFAULT_FLUTTER_LOADS[N]
    if N < 2:
        return None
    n1, n2 = sorted(DEFAULT_FLUTTER_LOADS)[-2:]
    y1, y2 = n1 * DEFAULT_FLUTTER_LOADS[n1], n2 * DEFAULT_FLUTTER_LOADS[n2]
    slope = (y2 - y1) / (1 / n2 - 1 / n1)  # N F_cr = y2 + slope (1/N - 1/n2)
    return (y2 + slope * (1 / N - 1 / n2)) / N


def default_load(N: int) -> float:
    """The default dead load F of N bars: 1.1 x the column's flutter load (8 digits); 0 for one
    bar, whose end constraint holds the block still at beta0 = 0 (a_X Xdot = 0), so that no load
    does work on it."""
    flutter = default_flutter_load(N)
    return 0.0 if flutter is None else float(f"{DEFAULT_LOAD_FACTOR * flutter:.8g}")


CONSTRAINTS = ("skate", "violin")
LOADINGS = ("dead", "spring")


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: its name (the FMU variable name, ``l[i]`` for a per-bar one), unit, range."""

    name: str
    kind: str  # "real", "integer" or "choice" (a choice is an FMI Integer coded 1, 2, ...)
    unit: str
    description: str
    #: a value, a function N -> value, or for a per-bar parameter a function (N, i) -> value
    default: Any
    per_bar: bool = False
    tunable: bool = False  # may change between co-simulation steps
    minimum: float | None = None
    maximum: float | None = None
    min_open: bool = False  # minimum excluded
    max_open: bool = False
    choices: tuple[str, ...] = ()

    def default_for(self, N: int, i: int | None = None):
        if self.per_bar:
            return self.default(N, i)
        return self.default(N) if callable(self.default) else self.default

    @property
    def allowed(self) -> str:
        """The allowed range in words, as error messages and docs print it."""
        if self.kind == "choice":
            codes = ", ".join(f"{c!r} (= {n})" for n, c in enumerate(self.choices, start=1))
            return f"one of {codes}"
        if self.kind == "integer":
            return f"an integer >= {int(self.minimum)}"
        lo = hi = None
        if self.minimum is not None:
            lo = f"{'>' if self.min_open else '>='} {self.minimum:g}"
        if self.maximum is not None:
            hi = f"{'<' if self.max_open else '<='} {self.maximum:g}"
        if lo and hi:
            return f"a finite number {lo} and {hi}"
        return f"a finite number {lo or hi}" if (lo or hi) else "a finite number"

    def code(self, value: str) -> int:
        """The FMI Integer of a choice: 1, 2, ... in the order of ``choices``."""
        return self.choices.index(self.check(value)) + 1

    def check(self, value: Any, name: str | None = None) -> Any:
        """Return ``value`` coerced to this parameter's type, or raise ParameterError."""
        name = name or self.name
        if self.kind == "choice":
            if isinstance(value, str):
                key = value.strip().lower()
                aliases = {"violin bow": "violin", "violin_bow": "violin", "violinbow": "violin"}
                key = aliases.get(key, key)
                if key in self.choices:
                    return key
                if key.isdigit():
                    value = int(key)
            if isinstance(value, (int, np.integer, float)) and not isinstance(value, bool):
                if float(value).is_integer() and 1 <= int(value) <= len(self.choices):
                    return self.choices[int(value) - 1]
            raise ParameterError(name, value, self.allowed)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(name, value, self.allowed) from None
        if isinstance(value, bool) or not math.isfinite(number):
            raise ParameterError(name, value, self.allowed)
        if self.kind == "integer":
            if not number.is_integer() or number < self.minimum:
                raise ParameterError(name, value, self.allowed)
            return int(number)
        if self.minimum is not None and (
            number < self.minimum or (self.min_open and number == self.minimum)
        ):
            raise ParameterError(name, value, self.allowed)
        if self.maximum is not None and (
            number > self.maximum or (self.max_open and number == self.maximum)
        ):
            raise ParameterError(name, value, self.allowed)
        return number


def _uniform(total: float, fraction: float = 1.0) -> Callable[[int, int], float]:
    return lambda N, i: fraction * total / N


def _default_k(N: int, i: int) -> float:
    return HEADLINE_K1 if i == 1 else 1.0


def _default_ci(N: int) -> float:
    return 1.5 if N <= 2 else 0.0


def _default_ce(N: int) -> float:
    return 0.0 if N <= 2 else 1.5


PARAMETER_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec("N", "integer", "1", "number of rigid bars", 2, minimum=1),
    ParameterSpec(
        "l", "real", "m", "length of bar i", _uniform(1.0), per_bar=True, minimum=0.0, min_open=True
    ),
    ParameterSpec(
        "m", "real", "kg", "point mass of bar i", _uniform(1.0), per_bar=True, minimum=0.0
    ),
    ParameterSpec(
        "d",
        "real",
        "m",
        "distance of the mass of bar i from hinge i (0 <= d[i] <= l[i])",
        _uniform(1.0, 0.5),
        per_bar=True,
        minimum=0.0,
    ),
    ParameterSpec(
        "J",
        "real",
        "kg.m2",
        "rotary inertia of bar i about its mass point (0: the paper's point mass; a uniform "
        "rod of mass m[i] and length l[i] has m[i] l[i]^2 / 12 about its centre)",
        lambda N, i: 0.0,
        per_bar=True,
        minimum=0.0,
    ),
    ParameterSpec(
        "k",
        "real",
        "N.m/rad",
        "rotational stiffness of hinge i, which joins bar i-1 to bar i",
        _default_k,
        per_bar=True,
        minimum=0.0,
        min_open=True,
    ),
    ParameterSpec("MX", "real", "kg", "mass of the sliding block", 0.0, minimum=0.0),
    ParameterSpec(
        "ML", "real", "kg", "mass of the non-holonomic device at the tip", 15.0, minimum=0.0
    ),
    ParameterSpec(
        "IrL", "real", "kg.m2", "rotational inertia of the device at the tip", 15.0, minimum=0.0
    ),
    ParameterSpec(
        "ce",
        "real",
        "N.s/m2",
        "external (air-drag) damping per unit length of the bars (default 0 for N <= 2, 1.5 for "
        "N >= 3: in place of the hinge damping, which makes a chain of short bars stiff)",
        _default_ce,
        tunable=True,
        minimum=0.0,
    ),
    ParameterSpec(
        "ci",
        "real",
        "N.m.s/rad",
        "internal rotational damping of every hinge (default 1.5 for N <= 2, 0 for N >= 3)",
        _default_ci,
        tunable=True,
        minimum=0.0,
    ),
    ParameterSpec(
        "ctL",
        "real",
        "N.s/m",
        "translational damping of the device at the tip",
        0.0,
        tunable=True,
        minimum=0.0,
    ),
    ParameterSpec(
        "crL",
        "real",
        "N.m.s/rad",
        "rotational damping of the device at the tip",
        0.0,
        tunable=True,
        minimum=0.0,
    ),
    ParameterSpec(
        "constraint",
        "choice",
        "1",
        "non-holonomic end constraint: 1 = skate, 2 = violin bow",
        "skate",
        choices=CONSTRAINTS,
    ),
    ParameterSpec(
        "beta0",
        "real",
        "rad",
        "misalignment of the constraint",
        0.0,
        minimum=-math.pi / 2,
        maximum=math.pi / 2,
        min_open=True,
        max_open=True,
    ),
    ParameterSpec(
        "loading",
        "choice",
        "1",
        "loading of the block: 1 = dead load F, 2 = spring K compressed by Delta",
        "dead",
        choices=LOADINGS,
    ),
    ParameterSpec(
        "F",
        "real",
        "N",
        "dead load on the block (positive compresses the column; default 1.1 x the flutter load "
        "of the default column of N bars, 0 for N = 1)",
        default_load,
        tunable=True,
    ),
    ParameterSpec(
        "K",
        "real",
        "N/m",
        "stiffness of the loading spring (spring loading; must be > 0 there)",
        100.0,
        tunable=True,
        minimum=0.0,
    ),
    ParameterSpec(
        "Delta",
        "real",
        "m",
        "imposed compressive displacement of the spring's far end",
        0.0,
        tunable=True,
    ),
)

SPECS: dict[str, ParameterSpec] = {spec.name: spec for spec in PARAMETER_SPECS}
PER_BAR = tuple(spec.name for spec in PARAMETER_SPECS if spec.per_bar)
TUNABLE = tuple(spec.name for spec in PARAMETER_SPECS if spec.tunable)

#: how a description names the bar before bar i: for i = 1 that is the block
_BAR_BEFORE = "bar i-1"


def per_bar_text(text: str, i: int | None = None) -> str:
    """A per-bar description for bar (or hinge) ``i``: 'i' replaced by the index and 'bar i-1'
    by the bar before it, the block for i = 1 (hinge 1 joins the block to bar 1). Without ``i``
    the generic text of the docs' tables, which says what 'bar i-1' is for i = 1."""
    if i is None:
        return text.replace(_BAR_BEFORE, f"{_BAR_BEFORE} (the block for i = 1)")
    text = text.replace(_BAR_BEFORE, "the block" if i == 1 else f"bar {i - 1}")
    return re.sub(r"\bi\b", str(i), text)


_INDEXED = re.compile(r"^\s*([A-Za-z_]\w*)\s*\[\s*(\d+)\s*\]\s*$")


def split_name(name: str, whole: bool = False) -> tuple[str, int | None]:
    """``'m[2]'`` -> ``('m', 2)``, ``'F'`` -> ``('F', None)``; raises ParameterError for an unknown
    name. With ``whole``, a bare per-bar name (``'m'``, all bars at once) is accepted too."""
    match = _INDEXED.match(name)
    base, index = (match.group(1), int(match.group(2))) if match else (name.strip(), None)
    spec = SPECS.get(base)
    if spec is None:
        known = ", ".join(s.name + ("[i]" if s.per_bar else "") for s in PARAMETER_SPECS)
        raise ParameterError(name, None, f"a known parameter name: {known}")
    if spec.per_bar and index is None and not whole:
        raise ParameterError(name, None, f"an indexed name {base}[i] with i = 1..N")
    if not spec.per_bar and index is not None:
        raise ParameterError(name, None, f"the plain name {base} (it is not per bar)")
    return base, index


@dataclass(frozen=True, eq=False)
class Parameters:
    """A validated parameter set. Per-bar values are tuples indexed 0..N-1 (bar i is ``l[i-1]``)."""

    N: int
    l: tuple[float, ...]
    m: tuple[float, ...]
    d: tuple[float, ...]
    J: tuple[float, ...]
    k: tuple[float, ...]
    MX: float
    ML: float
    IrL: float
    ce: float
    ci: float
    ctL: float
    crL: float
    constraint: str
    beta0: float
    loading: str
    F: float
    K: float
    Delta: float
    _checked: bool = field(default=False, repr=False, compare=False)

    def __post_init__(self):
        values = {}
        N = SPECS["N"].check(self.N)
        values["N"] = N
        for spec in PARAMETER_SPECS[1:]:
            raw = getattr(self, spec.name)
            if spec.per_bar:
                seq = tuple(np.atleast_1d(np.asarray(raw, dtype=object)).tolist())
                if len(seq) != N:
                    # (the FMU's copy of nhfmu has no nhfmu._text.counted)
                    allowed = f"{N} value{'' if N == 1 else 's'}, one per bar (N = {N})"
                    raise ParameterError(spec.name, raw, allowed)
                values[spec.name] = tuple(
                    spec.check(v, f"{spec.name}[{i}]") for i, v in enumerate(seq, 1)
                )
            else:
                values[spec.name] = spec.check(raw)
        for i, (d, l) in enumerate(zip(values["d"], values["l"], strict=False), 1):
            if d > l:
                raise ParameterError(f"d[{i}]", d, f"0 <= d[{i}] <= l[{i}] = {l:g}")
        if values["loading"] == "spring" and values["K"] <= 0:
            raise ParameterError("K", values["K"], "K > 0 for spring loading")
        for name, value in values.items():
            object.__setattr__(self, name, value)

    # --- access by FMU-style names -------------------------------------------------------
    def value(self, name: str):
        base, index = split_name(name)
        if index is None:
            return getattr(self, base)
        if not 1 <= index <= self.N:
            raise ParameterError(name, None, f"an index 1..{self.N}")
        return getattr(self, base)[index - 1]

    def replace(self, overrides: Mapping[str, Any] | None = None, **kwargs) -> Parameters:
        """A new set with some values changed: keys are names (``'F'``, ``'m[1]'``) or whole per-bar
        sequences (``m=[...]``). Changing ``N`` alone rebuilds the per-bar defaults for the new
        N."""
        changes = dict(overrides or {}, **kwargs)
        current = {
            f.name: getattr(self, f.name) for f in fields(self) if not f.name.startswith("_")
        }
        if "N" in changes:
            N = SPECS["N"].check(changes.pop("N"))
            if N != self.N:
                for base in PER_BAR:
                    current[base] = tuple(SPECS[base].default_for(N, i) for i in range(1, N + 1))
            current["N"] = N
        per_bar = {base: list(current[base]) for base in PER_BAR}
        for name, val in changes.items():
            base, index = split_name(name, whole=True)
            if index is None:
                current[base] = val
            else:
                if not 1 <= index <= current["N"]:
                    raise ParameterError(name, val, f"an index 1..{current['N']}")
                per_bar[base][index - 1] = val
                current[base] = per_bar[base]
        return Parameters(**current)

    def flat(self) -> dict[str, Any]:
        """Every value by its FMU variable name (``'l[1]'``, ``'F'``, ...)."""
        out: dict[str, Any] = {}
        for spec in PARAMETER_SPECS:
            v = getattr(self, spec.name)
            if spec.per_bar:
                out.update({f"{spec.name}[{i}]": x for i, x in enumerate(v, 1)})
            else:
                out[spec.name] = v
        return out

    def coded(self) -> dict[str, float | int]:
        """``flat()`` as an FMU takes its start values: without the structural N, choices as
        their integer codes (``constraint = 'violin'`` -> 2)."""
        return {
            name: (SPECS[split_name(name)[0]].code(v) if isinstance(v, str) else v)
            for name, v in self.flat().items()
            if name != "N"
        }

    def __eq__(self, other):
        return isinstance(other, Parameters) and self.flat() == other.flat()

    def __hash__(self):
        return hash(tuple(self.flat().items()))

    # --- derived quantities -----------------------------------------------------------
    @property
    def length(self) -> float:
        return float(sum(self.l))

    @property
    def bar_mass(self) -> float:
        return float(sum(self.m))

    @property
    def reference_stiffness(self) -> float:
        """k = k_2 of the paper's scaling (k_1 for a single bar)."""
        return self.k[1] if self.N > 1 else self.k[0]

    @property
    def load_reaction(self) -> float:
        """The compressive reaction p^QS the load produces on the straight column (beta0 = 0)."""
        return self.F if self.loading == "dead" else self.K * self.Delta


def default_parameters(N: int = 2, **overrides) -> Parameters:
    """The paper's headline case for N bars (uniform bars, L = 1 m, M = 1 kg,
    k = [k~_1, 1, ..., 1])."""
    N = SPECS["N"].check(N)
    values = {
        spec.name: (
            tuple(spec.default_for(N, i) for i in range(1, N + 1))
            if spec.per_bar
            else spec.default_for(N)
        )
        for spec in PARAMETER_SPECS
    }
    values["N"] = N
    params = Parameters(**values)
    return params.replace(overrides) if overrides else params


def rod_inertia(params: Parameters) -> tuple[float, ...]:
    """J_i = m_i l_i^2 / 12: each bar a uniform rod, its mass m_i at its centre."""
    return tuple(m * l * l / 12.0 for m, l in zip(params.m, params.l, strict=True))


def uniform_rod(N: int = 2, **overrides) -> Parameters:
    """The uniform-rod case of N bars: the defaults of N bars (a rod of length L = 1 m and mass
    M = 1 kg cut into N equal bars, each mass m_i = M/N at its bar's centre d_i = l_i/2) with the
    rotary inertia of a uniform bar, J_i = m_i l_i^2 / 12, so that the chain carries the rod's
    kinetic energy of rotation which point masses leave out. ``overrides`` apply after (J does not
    follow a changed m or l: set J too, or use ``rod_inertia``)."""
    params = default_parameters(N)
    return params.replace(J=rod_inertia(params)).replace(overrides)


#: the named parameter sets of N bars (the command line's ``--preset``): the paper's point
#: masses, and the uniform rod
PRESETS: dict[str, Callable[..., Parameters]] = {
    "paper": default_parameters,
    "uniform-rod": uniform_rod,
}


# --- the paper's dimensionless groups (Sec. 5) -------------------------------------------
@dataclass(frozen=True)
class Scales:
    """Reference length L, bar mass M, stiffness k = k_2 and time T = L sqrt(M/k)."""

    L: float
    M: float
    k: float

    @property
    def T(self) -> float:
        return self.L * math.sqrt(self.M / self.k)

    @property
    def damping(self) -> float:
        return math.sqrt(self.k * self.M)


def scales(params: Parameters) -> Scales:
    return Scales(params.length, params.bar_mass, params.reference_stiffness)


def dimensionless(params: Parameters) -> dict[str, Any]:
    """The paper's groups: xi = [d~, M~_L, I~_rL, k~_1] (d~ of bar 1),
    c = [c~_tL, c~_rL, c~_i, c~_e], and p~ (of the load), F~, K~, Delta~, M~_X, the time scale T."""
    s = scales(params)
    sq = s.damping
    return {
        "xi": (
            params.d[0] / params.l[0],
            params.ML / s.M,
            params.IrL / (s.L**2 * s.M),
            params.k[0] / s.k,
        ),
        "c": (
            params.ctL * s.L / sq,
            params.crL / (s.L * sq),
            params.ci / (s.L * sq),
            params.ce * s.L**2 / sq,
        ),
        "F": params.F * s.L / s.k,
        "K": params.K * s.L**2 / s.k,
        "Delta": params.Delta / s.L,
        "MX": params.MX / s.M,
        "p": params.load_reaction * s.L / s.k,
        "T": s.T,
    }


def from_dimensionless(xi, c=(0.0, 0.0, 0.0, 0.0), N: int = 2, **overrides) -> Parameters:
    """A uniform column with L = 1 m, M = 1 kg, k_2..k_N = 1 N m/rad carrying the paper's groups
    xi = [d~, M~_L, I~_rL, k~_1] and c = [c~_tL, c~_rL, c~_i, c~_e]; loads in ``overrides`` are then
    dimensionless too (F = F~, K = K~, Delta = Delta~)."""
    d_t, ML, IrL, k1 = (float(x) for x in xi)
    ctL, crL, ci, ce = (float(x) for x in c)
    base = default_parameters(N)
    l = 1.0 / N
    values = dict(
        l=[l] * N,
        m=[1.0 / N] * N,
        d=[d_t * l] * N,
        k=[k1] + [1.0] * (N - 1),
        ML=ML,
        IrL=IrL,
        ctL=ctL,
        crL=crL,
        ci=ci,
        ce=ce,
    )
    return base.replace(values).replace(overrides)


def with_tunables(params: Parameters, changes: Mapping[str, Any]) -> Parameters:
    """``params`` with tunable parameters (the load, the dampings) changed,
    ``{'F': 80.0, 'ci': 1.0}``; raises ParameterError for a fixed parameter or an invalid value."""
    for name in changes:
        if split_name(name)[0] not in TUNABLE:
            raise ParameterError(
                name, changes[name], f"a tunable parameter ({', '.join(TUNABLE)}); {name} is fixed"
            )
    return params.replace(changes) if changes else params


__all__ = [
    "CONSTRAINTS",
    "LOADINGS",
    "PARAMETER_SPECS",
    "SPECS",
    "PER_BAR",
    "TUNABLE",
    "ParameterError",
    "ParameterSpec",
    "Parameters",
    "default_flutter_load",
    "default_load",
    "default_parameters",
    "dimensionless",
    "PRESETS",
    "rod_inertia",
    "uniform_rod",
    "from_dimensionless",
    "scales",
    "Scales",
    "split_name",
    "with_tunables",
    "parameters_table_markdown",
]


def parameters_table_markdown(N: int = 2) -> str:
    """The parameter table of docs/physics.md, generated from PARAMETER_SPECS."""
    rows = [
        f"| name | unit | default (N = {N:d}) | allowed | tunable in the FMU | description |",
        "|---|---|---|---|---|---|",
    ]
    for spec in PARAMETER_SPECS:
        name = f"`{spec.name}[i]`" if spec.per_bar else f"`{spec.name}`"
        if spec.per_bar:
            default = ", ".join(f"{spec.default_for(N, i):g}" for i in range(1, N + 1))
        elif spec.kind == "choice":
            default = f"{spec.default} (= {spec.code(spec.default)})"
        else:
            default = f"{spec.default_for(N):g}"
        rows.append(
            f"| {name} | {spec.unit} | {default} | {spec.allowed} "
            f"| {'yes' if spec.tunable else 'no'} | "
            f"{per_bar_text(spec.description) if spec.per_bar else spec.description} |"
        )
    return "\n".join(rows)
