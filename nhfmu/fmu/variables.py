"""The variables of the project's FMUs, in value-reference order: one list per model, built from
``nhfmu.physics.parameters.PARAMETER_SPECS`` (the physical parameters) and the FMU-only parameters,
inputs and outputs below. The pythonfmu slaves register these, the builds write the
modelDescription's units, bounds and descriptions from them, and the documentation's tables are
generated from them.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..physics.dynamics import DEFAULT_OMEGA0
from ..physics.parameters import (
    PARAMETER_SPECS,
    ParameterSpec,
    default_parameters,
    per_bar_text,
)

# --- the column's FMU-only parameters: initial state, solver (the physical ones: PARAMETER_SPECS)
START_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        "theta_start", "real", "rad", "initial rotation of bar i", lambda N, i: 0.0, per_bar=True
    ),
    ParameterSpec(
        "omega_start",
        "real",
        "rad/s",
        "initial rotation rate of bar i",
        lambda N, i: DEFAULT_OMEGA0,
        per_bar=True,
    ),
    ParameterSpec(
        "X_start",
        "real",
        "m",
        "initial position of the sliding block (its velocity follows from the constraint)",
        0.0,
    ),
    ParameterSpec(
        "rtol",
        "real",
        "1",
        "relative tolerance of the internal adaptive integrator (DOP853)",
        1e-8,
        minimum=1e-14,
        maximum=1e-2,
    ),
)
START = {spec.name: spec for spec in START_SPECS}


# --- the FMU interface: every variable, in value-reference order --------------------------------
@dataclass(frozen=True)
class FmuVariable:
    """One FMU variable (the slave registers these, fmu_build writes units and docs from them)."""

    name: str
    type: str  # "Real", "Integer" or "Boolean" (FMI 2.0: an Integer 0/1)
    causality: str  # parameter, input, output, local
    variability: str  # fixed, tunable, continuous, constant
    unit: str | None
    description: str
    start: float | int | None = None
    spec: ParameterSpec | None = None
    base: str = ""  # the name without index
    index: int | None = None  # bar index 1..N for per-bar variables


#: outputs: (name, unit, description, per bar)
OUTPUTS = (
    ("theta", "rad", "rotation of bar i from the straight configuration", True),
    ("omega", "rad/s", "rotation rate of bar i", True),
    ("X", "m", "position of the sliding block", False),
    ("Xdot", "m/s", "velocity of the sliding block (from the constraint)", False),
    ("p", "N", "reaction of the non-holonomic constraint (its Lagrange multiplier)", False),
    ("xL", "m", "x coordinate of the tip (the constrained end)", False),
    ("yL", "m", "y coordinate of the tip (the constrained end)", False),
    ("E_kin", "J", "kinetic energy", False),
    ("E_pot", "J", "potential energy (hinge springs and load)", False),
    ("E_diss", "J", "energy dissipated by the viscous sources since the start", False),
    ("W_in", "J", "work done by the inputs F_in and torque[i] since the start", False),
    (
        "constraint_residual",
        "m/s",
        "|a(q) . qdot|, the violation of the constraint (zero to rounding)",
        False,
    ),
)
#: inputs: (name, unit, description, per bar)
INPUTS = (
    ("F_in", "N", "force on the block added to the load (positive compresses the column)", False),
    (
        "torque",
        "N.m",
        "torque at hinge i, turning bar i against bar i-1",
        True,
    ),
)


def model_variables(N: int, start_specs, inputs, outputs) -> list[FmuVariable]:
    """An FMU's variables for N bars in value-reference order: the physical parameters (from
    PARAMETER_SPECS: one source of truth), the FMU-only parameters ``start_specs``, the ``inputs``
    and ``outputs`` ((name, unit, description, per bar) rows), the structural N."""
    defaults = default_parameters(N).flat()
    out: list[FmuVariable] = []
    for spec in [s for s in PARAMETER_SPECS if s.name != "N"] + list(start_specs):
        typ = "Real" if spec.kind == "real" else "Integer"
        names = (
            [(f"{spec.name}[{i}]", i) for i in range(1, N + 1)]
            if spec.per_bar
            else [(spec.name, None)]
        )
        for name, i in names:
            if name in defaults:
                v = defaults[name]
                start = spec.code(v) if spec.kind == "choice" else v
            else:
                start = spec.default_for(N, i)
                start = float(start) if typ == "Real" else start
            desc = per_bar_text(spec.description, i) if i else spec.description
            out.append(
                FmuVariable(
                    name,
                    typ,
                    "parameter",
                    "tunable" if spec.tunable else "fixed",
                    spec.unit if typ == "Real" else None,
                    f"{desc} (allowed: {spec.allowed})",
                    start,
                    spec,
                    spec.name,
                    i,
                )
            )
    for group, causality in ((inputs, "input"), (outputs, "output")):
        for base, unit, desc, per_bar in group:
            names = [(f"{base}[{i}]", i) for i in range(1, N + 1)] if per_bar else [(base, None)]
            for name, i in names:
                out.append(
                    FmuVariable(
                        name,
                        "Real",
                        causality,
                        "continuous",
                        unit,
                        per_bar_text(desc, i) if i else desc,
                        0.0 if causality == "input" else None,
                        None,
                        base,
                        i,
                    )
                )
    out.append(
        FmuVariable(
            "N",
            "Integer",
            "local",
            "constant",
            None,
            "number of rigid bars (structural: fixed by the build, one FMU per N)",
            N,
            None,
            "N",
        )
    )
    return out


def fmu_variables(N: int) -> list[FmuVariable]:
    """The NonholonomicColumn FMU's variables for N bars, parameters first, the stability outputs
    (``stability_variables``) last."""
    return model_variables(N, START_SPECS, INPUTS, OUTPUTS) + stability_variables()


# --- the driven column's FMU (Sec. 7): its FMU-only parameters, inputs and outputs -------------
DRIVEN_START_SPECS: tuple[ParameterSpec, ...] = (
    START["X_start"],
    ParameterSpec(
        "hold_samples",
        "integer",
        "1",
        "number of input samples (theta_in, omega_in at the last "
        "communication points) whose Hermite polynomial prescribes the motion within a step: "
        "1 linear, 2 cubic, 3 quintic",
        3,
        minimum=1,
    ),
    ParameterSpec(
        "substeps",
        "integer",
        "1",
        "integration steps per communication step (RK4 for X, Simpson for the energy ledger)",
        1,
        minimum=1,
    ),
)
DRIVEN_START = {spec.name: spec for spec in DRIVEN_START_SPECS}

#: inputs: (name, unit, description, per bar)
DRIVEN_INPUTS = (
    ("F_in", "N", "force on the block added to the load (positive compresses the column)", False),
    ("theta_in", "rad", "imposed rotation of bar i", True),
    ("omega_in", "rad/s", "imposed rotation rate of bar i", True),
)
#: outputs: (name, unit, description, per bar)
DRIVEN_OUTPUTS = (
    ("X", "m", "position of the sliding block (the free coordinate)", False),
    ("Xdot", "m/s", "velocity of the sliding block (from the constraint)", False),
    ("p", "N", "reaction of the non-holonomic constraint (its Lagrange multiplier)", False),
    ("torque", "N.m", "actuator torque at hinge i that imposes the rotations", True),
    ("xL", "m", "x coordinate of the tip (the constrained end)", False),
    ("yL", "m", "y coordinate of the tip (the constrained end)", False),
    ("E_kin", "J", "kinetic energy", False),
    ("E_pot", "J", "potential energy (hinge springs and load)", False),
    ("E_diss", "J", "energy dissipated by the viscous sources since the start", False),
    ("W_in", "J", "work done by the actuators and F_in since the start", False),
)


def driven_fmu_variables(N: int) -> list[FmuVariable]:
    """The driven FMU's variables for N bars: the physical parameters of PARAMETER_SPECS, the
    FMU-only ones above, the inputs and the outputs (value-reference order)."""
    return model_variables(N, DRIVEN_START_SPECS, DRIVEN_INPUTS, DRIVEN_OUTPUTS)


#: the unit of a state's time derivative
DERIVATIVE_UNITS = {"rad": "rad/s", "m": "m/s", "rad/s": "rad/s2", "J": "W"}


def state_names(N: int) -> list[str]:
    """The continuous states in the order of the integration state
    z = [theta, X, omega, E_diss, W_in] (nhfmu.fmu.stepping): outputs of the FMU, so a host
    reads them by name."""
    bars = range(1, N + 1)
    return (
        [f"theta[{i}]" for i in bars] + ["X"] + [f"omega[{i}]" for i in bars] + ["E_diss", "W_in"]
    )


#: the linear stability of the column's equilibrium at the current load and block position, as
#: outputs (name, type, unit, description; a Boolean is an Integer 0/1 in FMI 2.0): computed by
#: the C core (column_stability.c; the pythonfmu FMU's through its compiled core,
#: nh_column_stability_outputs) when read after initialization, after a tunable parameter changed
#: and, where the equilibrium depends on X (spring loading, the violin bow with beta0 != 0), after
#: X moved; a pythonfmu FMU built without a C compiler steps the reference and computes none
STABILITY_OUTPUTS = (
    (
        "growth_rate",
        "Real",
        "1/s",
        "real part of the rightmost eigenvalue of the motion linearized about the equilibrium at "
        "the current load and block position (inputs F_in, torque not applied; positive: "
        "unstable); 0 where there is no equilibrium (stability_trusted = 0)",
    ),
    (
        "growth_frequency",
        "Real",
        "rad/s",
        "imaginary part (>= 0) of that rightmost eigenvalue: nonzero where the critical motion "
        "oscillates (flutter), 0 for a real eigenvalue (divergence)",
    ),
    (
        "stable",
        "Boolean",
        None,
        "1 where no eigenvalue's real part exceeds 1e-10 of the median eigenvalue modulus (at "
        "least 1e-10 /s), as nhfmu.analysis.stability decides (a lossless column on the "
        "imaginary axis counts as stable), else 0; a discrete output: in Model Exchange it "
        "changes at events only (its event indicator stable_indicator crosses zero where it "
        "changes)",
    ),
    (
        "stability_trusted",
        "Boolean",
        None,
        "1 where the rightmost eigenvalue carries its digits (its relative condition number "
        "times the machine epsilon at most 1e-11); 0 where it is ill-conditioned (near a double "
        "eigenvalue, e.g. at an undamped column's flutter load) or where the equilibrium branch "
        "followed from the unloaded column ends before the current load (beyond buckling); "
        "discrete as stable (event indicator trusted_indicator); 0, and every stability output "
        "0, in a pythonfmu FMU without its compiled core (built without a C compiler)",
    ),
)


#: the critical loads of the column's branch of equilibria at X = 0, as outputs (name, type,
#: unit, description)
CRITICAL_LOAD_OUTPUTS = (
    (
        "critical_loads_computed",
        "Boolean",
        None,
        "1 where the search for the critical loads ran to its end; 0 where it could not (its "
        "2000 spectra spent, or no spectrum at some load; or a pythonfmu FMU without its "
        "compiled core), and then the loads below are 0 and has_flutter_load = "
        "has_divergence_load = 0 say nothing",
    ),
    (
        "flutter_load",
        "Real",
        "N",
        "the compressive reaction p at which the column first flutters (a complex pair crosses "
        "to Re > 0) as its load grows from 0 (beta0 != 0: along the branch of equilibria at "
        "X = 0 followed from the unloaded column), as nhfmu.analysis.stability.critical_loads "
        "finds it (searched up to critical_loads_searched_to); 0 where has_flutter_load = 0",
    ),
    (
        "has_flutter_load",
        "Boolean",
        None,
        "1 where a flutter load was found in the range searched, 0 where none (or not computed)",
    ),
    (
        "divergence_load",
        "Real",
        "N",
        "the compressive reaction p at which the column first diverges (a real eigenvalue > 0), "
        "searched as flutter_load; 0 where has_divergence_load = 0",
    ),
    (
        "has_divergence_load",
        "Boolean",
        None,
        "1 where a divergence load was found in the range searched, 0 where none (or not computed)",
    ),
    (
        "critical_loads_searched_to",
        "Real",
        "N",
        "the block load P (F, or K Delta for spring loading) up to which the critical loads "
        "were searched: the first instability bracketed by doubling from min(k_i / l_i) / N (at "
        "most 2^30 times it), then 6 more doublings beyond it, or to where the branch of "
        "equilibria ends (a fold) if before (nhfmu.analysis.stability.critical_loads)",
    ),
    (
        "load_margin",
        "Real",
        "1",
        "the current reaction p of the equilibrium at the current X (F, or K (Delta - X) for "
        "spring loading, on the straight column) over the nearer critical load (1: at the "
        "boundary, above 1: beyond it); 0 where there is none",
    ),
)


def stability_variables() -> list[FmuVariable]:
    """The stability outputs as FMU variables (``STABILITY_OUTPUTS``, ``CRITICAL_LOAD_OUTPUTS``)."""
    return [
        FmuVariable(
            name,
            typ,
            "output",
            "continuous" if typ == "Real" else "discrete",
            unit,
            description,
            None,
            None,
            name,
        )
        for name, typ, unit, description in STABILITY_OUTPUTS + CRITICAL_LOAD_OUTPUTS
    ]


#: the Model Exchange event indicators (FMI 2.0: numberOfEventIndicators; FMI 3.0: the
#: EventIndicator variables), as local variables (name, unit, description): each crosses zero
#: where a stability flag changes, so that the flags, discrete outputs, change at state events
#: only (in Continuous-Time Mode they keep the values of the last event)
EVENT_INDICATORS = (
    (
        "stable_indicator",
        "1/s",
        "event indicator of stable: the noise level of a growth rate (1e-10 of the median "
        "eigenvalue modulus, at least 1e-10 /s) minus growth_rate, >= 0 where stable = 1; -1 "
        "where there is no equilibrium",
    ),
    (
        "trusted_indicator",
        "1",
        "event indicator of stability_trusted: ln(1e-11 / (condition number x machine epsilon)) "
        "of the rightmost eigenvalue (within +-100), >= 0 where stability_trusted = 1; -1 where "
        "there is no equilibrium",
    ),
)


def event_indicator_variables() -> list[FmuVariable]:
    """The event indicators (``EVENT_INDICATORS``) as local variables."""
    return [
        FmuVariable(name, "Real", "local", "continuous", unit, description, None, None, name)
        for name, unit, description in EVENT_INDICATORS
    ]


def native_variables(N: int) -> list[FmuVariable]:
    """The pythonfmu FMU's variables (same order, hence the same value references: the stability
    outputs after N), one ``der(...)`` local per continuous state, then the event indicators
    (``EVENT_INDICATORS``)."""
    variables = fmu_variables(N)
    by_name = {v.name: v for v in variables}
    for state in state_names(N):
        v = by_name[state]
        variables.append(
            FmuVariable(
                f"der({state})",
                "Real",
                "local",
                "continuous",
                DERIVATIVE_UNITS[v.unit],
                f"time derivative of {state} (a Model Exchange state derivative)",
                None,
                None,
                f"der({v.base})",
                v.index,
            )
        )
    return variables + event_indicator_variables()


__all__ = [
    "FmuVariable",
    "model_variables",
    "fmu_variables",
    "driven_fmu_variables",
    "START_SPECS",
    "START",
    "INPUTS",
    "OUTPUTS",
    "DRIVEN_START_SPECS",
    "DRIVEN_START",
    "DRIVEN_INPUTS",
    "DRIVEN_OUTPUTS",
    "STABILITY_OUTPUTS",
    "CRITICAL_LOAD_OUTPUTS",
    "stability_variables",
    "EVENT_INDICATORS",
    "event_indicator_variables",
]
