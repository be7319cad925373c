"""The native FMU's stability outputs (growth_rate, growth_frequency, stable, stability_trusted)
against the library: the C core's equilibrium, exact Jacobian and eigenvalue solver
(column_stability.c, eigen.c) over a grid of N, constraints, loadings, beta0 and dampings against
``nhfmu.analysis`` (``equilibrium`` and ``linear_model(...).eigenvalues()`` at the same X); then the
FMU itself: a parameter changed mid-run in Co-Simulation and Model Exchange, FMI 2.0 against 3.0,
the validation."""

from __future__ import annotations

import ctypes
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from nhfmu.analysis.equilibria import equilibrium
from nhfmu.analysis.hopf import TRUST_RTOL
from nhfmu.analysis.stability import linear_model
from nhfmu.errors import EquilibriumError
from nhfmu.fmu.building.compiler import build_core_library
from nhfmu.fmu.stepping.compiled_stepper import CompiledSimulation, CriticalLoads
from nhfmu.physics.parameters import default_parameters, uniform_rod

#: the library's Newton polish factors T(lambda) at an eigenvalue: singular, as it should be
pytestmark = pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")

#: the bars of the grid (the core is built once per N)
GRID_N = (2, 3, 5, 10, 20, 50)
#: the damping sources, each alone, none and all together
DAMPINGS = ({}, {"ce": 0.7}, {"ci": 1.1}, {"ctL": 0.4}, {"crL": 0.2})
ALL_DAMPINGS = {"ce": 0.7, "ci": 1.1, "ctL": 0.4, "crL": 0.2}
#: the agreement asked of a trusted rightmost eigenvalue, relative to its modulus: the FMU's own
#: error is below 1e-11 relative (its trust threshold) times the QR's backward-error constant
RTOL = 1e-9
EPS = np.finfo(float).eps


def stability_type(N: int):
    """NhStability of column_stability.h for N bars."""
    return type(
        f"Stability{N}",
        (ctypes.Structure,),
        {
            "_fields_": [
                ("has_equilibrium", ctypes.c_bool),
                ("growth_rate", ctypes.c_double),
                ("growth_frequency", ctypes.c_double),
                ("stable", ctypes.c_bool),
                ("trusted", ctypes.c_bool),
                ("condition", ctypes.c_double),
                ("theta", ctypes.c_double * N),
                ("reaction", ctypes.c_double),
                ("noise", ctypes.c_double),
            ]
        },
    )


class StabilityCore:
    """nh_column_create and nh_column_stability of one N's core library."""

    def __init__(self, path, N: int):
        self.N = N
        self.lib = lib = ctypes.CDLL(str(path))
        vp = ctypes.c_void_p
        lib.nh_column_create.restype = vp
        lib.nh_column_create.argtypes = [vp, ctypes.c_char_p, ctypes.c_size_t]
        lib.nh_column_free.argtypes = [vp]
        lib.nh_column_stability.restype = ctypes.c_int
        lib.nh_column_stability.argtypes = [vp, ctypes.c_double, vp]
        lib.nh_stability_depends_on_X.restype = ctypes.c_bool
        lib.nh_stability_depends_on_X.argtypes = [vp]
        lib.nh_column_critical_loads.restype = ctypes.c_int
        lib.nh_column_critical_loads.argtypes = [vp, vp]
        self.type = stability_type(N)

    def _handle(self, params):
        values = np.array(list(params.coded().values()), dtype=float)
        message = ctypes.create_string_buffer(16384)
        handle = self.lib.nh_column_create(values.ctypes.data_as(ctypes.c_void_p), message, 16384)
        assert handle, message.value.decode()
        return handle

    def stability(self, params, X: float = 0.0):
        handle = self._handle(params)
        result = self.type()
        try:
            assert self.lib.nh_column_stability(handle, X, ctypes.byref(result)) == 0
            depends = self.lib.nh_stability_depends_on_X(handle)
        finally:
            self.lib.nh_column_free(handle)
        return result, depends

    def critical_loads(self, params):
        handle = self._handle(params)
        result = CriticalLoads()
        try:
            assert self.lib.nh_column_critical_loads(handle, ctypes.byref(result)) == 0
        finally:
            self.lib.nh_column_free(handle)
        return result


@pytest.fixture(scope="module")
def cores(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stability_core")
    with ThreadPoolExecutor(2) as pool:
        paths = list(pool.map(lambda N: build_core_library(N, folder), GRID_N))
    return {N: StabilityCore(path, N) for N, path in zip(GRID_N, paths, strict=True)}


def case(N, constraint, loading, beta0, damping, rng):
    """Non-uniform bars (a fixed total length 1), the given damping, a load within reach of the
    critical ones (the straight column's flutter load is ~ (k / l) / N to ~100 times it)."""
    l = rng.uniform(0.5, 1.5, N)
    l /= l.sum()
    k = rng.uniform(0.5, 5.0, N)
    scale = float(np.min(k / l))
    changes = {
        "l": l.tolist(),
        "m": rng.uniform(0.5, 1.5, N).tolist(),
        "d": (l * rng.uniform(0.1, 0.9, N)).tolist(),
        "k": k.tolist(),
        "MX": 0.3,
        "ML": float(rng.uniform(0.5, 5.0)),
        "IrL": float(rng.uniform(0.1, 3.0)),
        "ce": 0.0,
        "ci": 0.0,
        "ctL": 0.0,
        "crL": 0.0,
        **damping,
        "constraint": constraint,
        "loading": loading,
        "beta0": beta0,
    }
    if loading == "dead":
        share = rng.uniform(-0.2, 0.6) if beta0 else rng.uniform(-1, 30)
        changes["F"] = float(share * scale / N)
    else:
        changes["K"] = 10.0 * scale
        share = rng.uniform(-0.02, 0.06) if beta0 else rng.uniform(-0.1, 3.0)
        changes["Delta"] = float(share / N)
    return default_parameters(N).replace(changes)


def library_spectrum(params, X):
    """The library's 2N eigenvalues at the equilibrium at X, and its reduced pencil."""
    lin = linear_model(params, equilibrium(params, X=X))
    return lin.eigenvalues(), lin.pencil()


def check_against_library(core, params, X):
    """The core's rightmost eigenvalue equals the library's to RTOL where the core trusts it; the
    one it finds is the rightmost to the library too (or within the noise of it, where several
    share the real part: the lossless column); stable agrees with the library's verdict."""
    got, depends = core.stability(params, X)
    x_cyclic = params.loading == "dead" and (params.constraint == "skate" or params.beta0 == 0)
    assert depends == (not x_cyclic)
    if not got.has_equilibrium:  # the branch from the unloaded column ends before the load
        with pytest.raises(EquilibriumError):
            equilibrium(params, X=X)
        return None
    lam, pencil = library_spectrum(params, X)
    value = complex(got.growth_rate, got.growth_frequency)
    nearest = lam[np.argmin(np.abs(lam - value))]
    # the library's eigenvalue polished on its own pencil by Newton's method (the undamped dense
    # path leaves up to ~1e-7 relative on long chains: N = 50), and the library's verdict on
    # its conditioning (hopf.TRUST_RTOL)
    triplet = pencil.refine(nearest)
    reference = triplet.value if nearest.imag >= 0 else np.conj(triplet.value)
    ill_conditioned = pencil.condition(triplet) * EPS > TRUST_RTOL
    noise = 1e-10 * max(1.0, float(np.median(np.abs(lam))))
    label = (params.N, params.constraint, params.loading, params.beta0, got.condition)
    if ill_conditioned:
        assert not got.trusted, label
    if got.trusted:
        assert abs(value - reference) <= RTOL * abs(reference), label
        assert abs(nearest - reference) <= 1e-6 * abs(reference), label  # the same eigenvalue
        assert nearest.real >= lam.real.max() - max(noise, RTOL * abs(nearest)), label
    assert got.stable == (not lam.real.max() > noise) or abs(lam.real.max()) < 1e3 * noise, label
    return got.trusted


def test_rightmost_eigenvalue_matches_the_library_over_the_grid(cores):
    """N = 2 .. 50, skate and violin bow, dead and spring loading, beta0 = 0 and 0.15, no damping,
    each source alone and all together, random bars and loads, X = 0 and X != 0: a few hundred
    cases. Most are trusted (the test would be empty otherwise)."""
    rng = np.random.default_rng(28)
    trusted = total = without = 0
    for N in GRID_N:
        for constraint in ("skate", "violin"):
            for loading in ("dead", "spring"):
                for beta0 in (0.0, 0.15):
                    for damping in (*DAMPINGS, ALL_DAMPINGS):
                        params = case(N, constraint, loading, beta0, damping, rng)
                        X = 0.0 if (N + len(damping)) % 2 else float(rng.uniform(-0.05, 0.05))
                        verdict = check_against_library(cores[N], params, X)
                        trusted += bool(verdict)
                        without += verdict is None
                        total += 1
    assert total == len(GRID_N) * 2 * 2 * 2 * 6
    assert without < 0.1 * total and trusted >= 0.8 * (total - without), (trusted, without, total)


def test_rotary_inertia_is_in_the_pencil(cores):
    """The uniform rod (J_i = m_i l_i^2 / 12, ``--preset uniform-rod``): the core's rightmost
    eigenvalue equals the library's, both constraints and loadings, beta0 = 0 and != 0, N = 2 ..
    50, and differs from the point masses' (J = 0) by more than the tolerance (at N = 50 the
    bars' J are ~1e-6 kg m^2: the slowest mode moves by ~4e-7 relative)."""
    for N in GRID_N:
        for constraint in ("skate", "violin"):
            for loading, load in (("dead", {"F": 20.0}), ("spring", {"K": 100.0, "Delta": 0.1})):
                for beta0 in (0.0, 0.1):
                    rod = uniform_rod(
                        N, constraint=constraint, loading=loading, beta0=beta0, **load
                    )
                    if check_against_library(cores[N], rod, 0.01) is None:
                        continue
                    point_masses = rod.replace(J=[0.0] * N)
                    a, _ = cores[N].stability(rod, 0.01)
                    b, _ = cores[N].stability(point_masses, 0.01)
                    gap = abs(
                        complex(a.growth_rate, a.growth_frequency)
                        - complex(b.growth_rate, b.growth_frequency)
                    )
                    assert gap > 10 * RTOL * abs(complex(b.growth_rate, b.growth_frequency)), (
                        N,
                        constraint,
                    )


def test_spectrum_moves_with_X_where_the_equilibrium_depends_on_it(cores):
    """The spring's load K (Delta - X) and the violin bow's w_N at beta0 != 0 follow X: the core's
    eigenvalue changes with X as the library's does, and not at all where X is cyclic."""
    core = cores[3]
    rng = np.random.default_rng(3)
    for constraint, loading, beta0 in (("skate", "spring", 0.0), ("violin", "dead", 0.15)):
        params = case(3, constraint, loading, beta0, ALL_DAMPINGS, rng)
        a, _ = core.stability(params, 0.0)
        b, _ = core.stability(params, 0.04)
        assert abs(a.growth_rate - b.growth_rate) > 1e-6
        check_against_library(core, params, 0.04)
    params = case(3, "skate", "dead", 0.15, ALL_DAMPINGS, rng)
    a, _ = core.stability(params, 0.0)
    b, _ = core.stability(params, 0.04)
    assert (a.growth_rate, a.growth_frequency) == (b.growth_rate, b.growth_frequency)


def test_lossless_flutter_point_is_not_trusted_and_beyond_it_unstable(cores):
    """Without damping the straight column's flutter is a collision of two eigenvalues on the
    imaginary axis (a double eigenvalue: ill-conditioned): just below it the core does not trust
    the eigenvalue, beyond it the pair has split off the axis and the column is unstable."""
    from nhfmu.analysis.stability import critical_loads

    core = cores[2]
    params = default_parameters(2).replace(ci=0.0)
    F_cr = critical_loads(params, divergence=False).flutter
    below, _ = core.stability(params.replace(F=F_cr * (1 - 1e-12)))
    beyond, _ = core.stability(params.replace(F=F_cr * 1.01))
    assert not below.trusted
    assert not beyond.stable and beyond.growth_rate > 0 and beyond.trusted
    check_against_library(core, params.replace(F=F_cr * 1.01), 0.0)
    well_below, _ = core.stability(params.replace(F=0.5 * F_cr))
    assert well_below.stable and well_below.trusted


def test_no_equilibrium_beyond_the_fold(cores):
    """A misaligned skate loaded beyond its fold (the branch from the unloaded column ends):
    no equilibrium, as the library's BranchEndError says."""
    from nhfmu.analysis.stability import critical_loads
    from nhfmu.errors import BranchEndError

    core = cores[2]
    params = default_parameters(2).replace(beta0=0.1, ci=1.5)
    fold = critical_loads(params).buckling_control
    assert fold is not None
    got, _ = core.stability(params.replace(F=fold * 1.05))
    assert not got.has_equilibrium
    with pytest.raises(BranchEndError):
        equilibrium(params.replace(F=fold * 1.05))
    got, _ = core.stability(params.replace(F=fold * 0.9))
    assert got.has_equilibrium
    check_against_library(core, params.replace(F=fold * 0.9), 0.0)


#: the critical-load grid: (N, beta0 values, damping sets) per chain length; every constraint and
#: loading. Long chains (N >= 20) with tip damping alone (ctL or crL) or none keep internal modes
#: nearly lossless: their crossings are collisions near the axis, decided at the noise level
#: (1e-10 of the median modulus) by eigenvalues whose error is ~eps ||A|| (ill-conditioned: the
#: C's and the library's dense solvers may find other first crossings there); their verdict is
#: tested on its own (test_critical_loads_at_the_noise_level)
CRITICAL_GRID = (
    (2, (0.0, 0.15, -0.4), (*DAMPINGS, ALL_DAMPINGS)),
    (3, (0.15, -0.4), (*DAMPINGS, ALL_DAMPINGS)),
    (5, (0.0, 0.15), ({"ci": 1.1}, {"ctL": 0.4}, ALL_DAMPINGS)),
    (10, (0.0, -0.4), ({"ce": 0.7}, ALL_DAMPINGS)),
    (20, (0.0, 0.15), ({"ce": 0.7}, ALL_DAMPINGS)),
    (50, (0.0,), ({"ci": 1.1}, ALL_DAMPINGS)),
)


def check_critical_loads(core, params):
    """The core's flutter and divergence reactions equal nhfmu.analysis.stability.critical_loads'
    to RTOL (the same bracket, scan, continuation and Brent's method, to 1e-13), found where the
    library finds them; the range searched, as the block load P, to 1e-12, or where the branch of
    equilibria ends (a fold: where either continuation loses the branch, within ~1e-8 of the
    load by the step control) to 1e-6.
    The largest relative difference."""
    from nhfmu.analysis.stability import critical_loads

    got, lib = core.critical_loads(params), critical_loads(params)
    label = (params.N, params.constraint, params.loading, params.beta0)
    assert got.computed, label
    worst = 0.0
    for has, value, reference in (
        (got.has_flutter, got.flutter, lib.flutter),
        (got.has_divergence, got.divergence, lib.divergence),
    ):
        assert has == (reference is not None), (label, value, reference)
        if has:
            worst = max(worst, abs(value - reference) / abs(reference))
    assert worst <= RTOL, (label, worst)
    searched = lib.searched_to * (params.K if params.loading == "spring" else 1.0)
    ends = lib.buckling is not None or lib.buckling_searched_to is not None
    bound = 1e-6 if ends and params.beta0 else 1e-12
    assert abs(got.searched_to - searched) <= bound * searched, (label, got.searched_to, searched)
    return worst


def test_critical_loads_match_the_library(cores):
    """N = 2 .. 50, skate and violin bow, dead and spring loading, beta0 = 0 and != 0 (the branch
    of equilibria followed along the load), no damping, each source alone and all together
    (CRITICAL_GRID), random bars and loads: the critical loads equal the library's."""
    rng = np.random.default_rng(30)
    total = 0
    for N, betas, dampings in CRITICAL_GRID:
        for constraint in ("skate", "violin"):
            for loading in ("dead", "spring"):
                for beta0 in betas:
                    for damping in dampings:
                        check_critical_loads(
                            cores[N], case(N, constraint, loading, beta0, damping, rng)
                        )
                        total += 1
    assert total >= 150


def at_load(params, reaction):
    """The straight column loaded to the reaction p (F = p, or Delta = p / K)."""
    if params.loading == "dead":
        return params.replace(F=reaction)
    return params.replace(Delta=reaction / params.K)


def test_critical_loads_at_the_noise_level(cores):
    """The long chains left out of CRITICAL_GRID (N = 20 and 50, beta0 = 0, tip damping alone or
    none: nearly lossless internal modes, whose collisions near the axis are decided at the noise
    level): each critical load equals the library's to RTOL, or the two loads cannot be told
    apart: the library's rightmost growth rate at the core's load is within its noise level
    (1e-10 of the median modulus) of 0, and the core's at the library's load within its error
    bound (the noise level, or condition eps |lambda| where the eigenvalue is ill-conditioned);
    the growth rate creeps along 0 there, so rounding moves the first crossing (by 1e-5 of the
    load at N = 50 on another floating-point path, the eigenvalue itself trusted); where the
    core found none, the library's lies beyond critical_loads_searched_to. Most agree."""
    from nhfmu.analysis.stability import critical_loads

    rng = np.random.default_rng(31)
    agreed = total = 0
    for N in (20, 50):
        for constraint in ("skate", "violin"):
            for loading in ("dead", "spring"):
                for damping in ({}, {"ctL": 0.4}, {"crL": 0.2}):
                    params = case(N, constraint, loading, 0.0, damping, rng)
                    got, lib = cores[N].critical_loads(params), critical_loads(params)
                    assert got.computed
                    for has, value, reference in (
                        (got.has_flutter, got.flutter, lib.flutter),
                        (got.has_divergence, got.divergence, lib.divergence),
                    ):
                        total += 1
                        if has == (reference is not None) and (
                            not has or abs(value - reference) <= RTOL * abs(reference)
                        ):
                            agreed += 1
                            continue
                        label = (N, constraint, loading, damping, value, reference)
                        if not has:  # none below the range searched (the first bracket differed)
                            assert reference > got.searched_to, (label, got.searched_to)
                            continue
                        lam, _ = library_spectrum(at_load(params, value), 0.0)
                        noise = 1e-10 * max(1.0, float(np.median(np.abs(lam))))
                        assert abs(lam.real.max()) <= noise, label
                        if reference is not None:
                            ours, _ = cores[N].stability(at_load(params, reference))
                            # its error bound: the noise level, or condition eps |lambda| where
                            # the eigenvalue is ill-conditioned
                            size = abs(complex(ours.growth_rate, ours.growth_frequency))
                            bound = max(ours.noise, ours.condition * EPS * size)
                            assert abs(ours.growth_rate) <= bound, (label, ours.growth_rate)
    assert total == 48 and agreed >= 36, agreed


def low_spectrum(core, params, s):
    """The C's low end at load value s (nh_column_low_spectrum), as complex numbers."""
    lib = core.lib
    lib.nh_column_low_spectrum.restype = ctypes.c_int
    lib.nh_column_low_spectrum.argtypes = [
        ctypes.c_void_p,
        ctypes.c_double,
        ctypes.c_void_p,
        ctypes.c_void_p,
    ]
    handle = core._handle(params)
    wr, wi = (ctypes.c_double * 16)(), (ctypes.c_double * 16)()
    try:
        count = lib.nh_column_low_spectrum(handle, s, wr, wi)
    finally:
        lib.nh_column_free(handle)
    return np.array([complex(wr[i], wi[i]) for i in range(count)])


def test_low_end_by_arnoldi_equals_the_pencils(cores):
    """The low end the critical loads' search follows from N = 33 on (Arnoldi's method in the C,
    no dense QR), at N = 50: its eigenvalues are the 8 of smallest modulus of the library's
    pencil (complex pairs whole), each equal to the pencil's own, polished by Newton's method on
    T(lambda), to RTOL where the pencil's condition trusts it; straight and bent, skate and violin
    bow, dead and spring loading, damped (each source, all together) and undamped, at loads
    below and beyond the critical ones."""
    from nhfmu.analysis.equilibria import with_load

    rng = np.random.default_rng(33)
    core, compared = cores[50], 0
    for constraint in ("skate", "violin"):
        for loading in ("dead", "spring"):
            for beta0 in (0.0, 0.15):
                for damping in ({}, {"ce": 0.7}, {"crL": 0.2}, ALL_DAMPINGS):
                    params = case(50, constraint, loading, beta0, damping, rng)
                    # the load parameter of the search: the reaction p on the straight column
                    if beta0 == 0:
                        s = params.F if loading == "dead" else params.K * params.Delta
                        pencil = linear_model(params, p=s).pencil()
                    else:
                        s = params.F if loading == "dead" else params.Delta
                        bent = with_load(params, s)
                        pencil = linear_model(bent, equilibrium(bent)).pencil()
                    got = low_spectrum(core, params, s)
                    label = (constraint, loading, beta0, damping, s)
                    assert len(got) in (8, 9), label  # converged: the dense path not needed
                    triplets = [pencil.refine(lam) for lam in pencil.low_eigenvalues(12)]
                    reference = np.array([t.value for t in triplets])
                    trusted = np.array([pencil.condition(t) * EPS <= TRUST_RTOL for t in triplets])
                    order = np.argsort(np.abs(reference))
                    reference, trusted = reference[order], trusted[order]
                    # the same eigenvalues: the len(got) of smallest modulus (a pair at the edge
                    # whole, the C's ninth), each once
                    low = reference[: len(got)]
                    nearest = [int(np.argmin(np.abs(low - value))) for value in got]
                    assert sorted(nearest) == list(range(len(got))), (label, got, low)
                    for value, k in zip(got, nearest, strict=True):
                        if trusted[k]:
                            assert abs(value - low[k]) <= RTOL * abs(low[k]), (label, value, low[k])
                            compared += 1
    assert compared >= 200


def _pointer(array):
    return np.ascontiguousarray(array).ctypes.data_as(ctypes.c_void_p)


def test_jacobians_at_rest_are_the_directional_derivatives(cores):
    """The shortcuts of the linearization and of Newton's method in the physics:
    column_static_force is R at rest (column_lagrange_rhs at qdot = 0, bit for bit) and the
    library's -grad V; row j of column_constraint_jacobian_dual (column_damping_jacobian_dual) is
    column_constraint_vector_dual (column_damping_force_dual) seeded along q_j (qdot_j), bit for
    bit: the same Jacobians with the sines and cosines taken once."""
    from nhfmu.physics.model import Column as LibraryColumn

    rng = np.random.default_rng(5)
    vp = ctypes.c_void_p
    for N in (5, 20):
        lib = cores[N].lib
        lib.nh_column_constants.restype = vp
        lib.nh_column_constants.argtypes = [vp]
        for name, count in (
            ("column_static_force_real", 3),
            ("column_lagrange_rhs_real", 5),
            ("column_constraint_jacobian_dual", 3),
            ("column_damping_jacobian_dual", 3),
            ("column_constraint_vector_dual", 3),
            ("column_damping_force_dual", 4),
        ):
            getattr(lib, name).restype = None
            getattr(lib, name).argtypes = [vp] * count
        for constraint in ("skate", "violin"):
            for loading in ("dead", "spring"):
                params = case(N, constraint, loading, 0.15, ALL_DAMPINGS, rng)
                handle = cores[N]._handle(params)
                try:
                    cc = lib.nh_column_constants(handle)
                    q = rng.normal(size=N + 1) * 0.3
                    static, rest = np.empty(N + 1), np.empty(N + 1)
                    lib.column_static_force_real(cc, _pointer(q), _pointer(static))
                    zeros = np.zeros(N + 1)
                    lib.column_lagrange_rhs_real(
                        cc, _pointer(q), _pointer(zeros), None, _pointer(rest)
                    )
                    assert np.array_equal(static, rest)
                    reference = -LibraryColumn(params).potential_gradient(q)
                    scale = np.max(params.k) * np.max(np.abs(q)) + params.K + abs(params.F)
                    assert np.allclose(static, reference, rtol=0, atol=1e-13 * scale)
                    rows, damping = np.empty((N + 1, N + 1, 2)), np.empty((N + 1, N + 1, 2))
                    lib.column_constraint_jacobian_dual(cc, _pointer(q), rows.ctypes.data)
                    lib.column_damping_jacobian_dual(cc, _pointer(q), damping.ctypes.data)
                    still = np.stack([q, zeros], axis=1)
                    for j, unit in enumerate(np.eye(N + 1)):
                        a, Cq = np.empty((N + 1, 2)), np.empty((N + 1, 2))
                        seeded = np.stack([q, unit], axis=1)
                        lib.column_constraint_vector_dual(cc, _pointer(seeded), a.ctypes.data)
                        assert np.array_equal(rows[j], a), (N, constraint, j)
                        qdot = np.stack([zeros, unit], axis=1)
                        lib.column_damping_force_dual(
                            cc, _pointer(still), _pointer(qdot), Cq.ctypes.data
                        )
                        assert np.array_equal(damping[j], Cq), (N, constraint, j)
                        assert np.any(Cq[:, 1])  # every direction is damped here
                finally:
                    lib.nh_column_free(handle)


# --- the FMU itself --------------------------------------------------------------------------
FLAGS = ("stable", "stability_trusted")


class Column:
    """A native column FMU (N = 2) through fmpy: FMI 2.0 Co-Simulation or Model Exchange, or
    FMI 3.0 Co-Simulation; parameters set at initialization, the stability outputs read."""

    def __init__(self, path, params, X_start=0.0, model_exchange=False, theta=(0.0, 0.0)):
        self.md = read_model_description(str(path))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        unzip = extract(str(path))
        if self.fmi3:
            self.fmu = FMU3Slave(
                guid=self.md.guid,
                unzipDirectory=unzip,
                modelIdentifier=self.md.coSimulation.modelIdentifier,
                instanceName="column",
            )
            self.fmu.instantiate()
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            kind = FMU2Model if model_exchange else FMU2Slave
            info = self.md.modelExchange if model_exchange else self.md.coSimulation
            self.fmu = kind(
                guid=self.md.guid,
                unzipDirectory=unzip,
                modelIdentifier=info.modelIdentifier,
                instanceName="column",
            )
            self.fmu.instantiate()
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        starts = {f"theta_start[{i}]": value for i, value in enumerate(theta, 1)}
        self.set(**params.coded(), X_start=X_start, **starts)
        self.fmu.exitInitializationMode()
        self.model_exchange = model_exchange
        if model_exchange:
            self.fmu.enterContinuousTimeMode()
        self.time = 0.0

    def set(self, **values):
        for name, value in values.items():
            vr = [self.vr[name]]
            if self.types[name] in ("Real", "Float64"):
                (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(vr, [float(value)])
            else:
                (self.fmu.setInt32 if self.fmi3 else self.fmu.setInteger)(vr, [int(value)])

    def real(self, name):
        return (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)([self.vr[name]])[0]

    def stability(self):
        get = self.fmu.getBoolean if self.fmi3 else self.fmu.getInteger  # FMI 3.0: Boolean
        flags = [int(flag) for flag in get([self.vr[n] for n in FLAGS])]
        return complex(self.real("growth_rate"), self.real("growth_frequency")), tuple(flags)

    def step(self, h, n=1):
        for _ in range(n):
            self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
            self.time += h

    def set_X(self, X):
        """Model Exchange: the host's continuous state X moved."""
        n = self.md.numberOfContinuousStates
        x = (ctypes.c_double * n)()
        self.fmu.getContinuousStates(x, n)
        x[2] = X  # z = [theta[1], theta[2], X, ...]
        self.fmu.setContinuousStates(x, n)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def library_rightmost(params, X):
    lam, _ = library_spectrum(params, X)
    return lam[0]


def test_a_parameter_changed_mid_run_updates_them_in_co_simulation(native_builds):
    """The headline column (flutter at F = 76.3) at F = 70: stable; F = 80 set between steps:
    unstable (a flutter pair: growth_frequency > 0), each equal to the library; ce set too."""
    params = default_parameters(2).replace(F=70.0)
    fmu = Column(native_builds[2], params)
    lam, flags = fmu.stability()
    assert abs(lam - library_rightmost(params, 0.0)) <= RTOL * abs(lam)
    assert flags == (1, 1) and lam.real < 0
    fmu.step(0.01, 10)
    assert fmu.stability() == (lam, flags)  # no parameter changed: the cached values
    for changes in ({"F": 80.0}, {"F": 80.0, "ce": 0.5}):
        fmu.set(**changes)  # Co-Simulation: in effect from the next step on
        assert fmu.stability() == (lam, flags)
        fmu.step(0.01)
        params = params.replace(changes)
        changed, flags = fmu.stability()
        reference = library_rightmost(params, 0.0)
        assert abs(changed - reference) <= RTOL * abs(reference)
        assert flags == (0, 1) and changed.real > 0 and changed.imag > 0 and changed != lam
        lam = changed
    fmu.close()


def test_spring_loading_follows_X_in_co_simulation_and_model_exchange(native_builds):
    """Spring loading: the load K (Delta - X) moves with the block; the outputs at the block's
    current X equal the library's there, in Co-Simulation after steps and in Model Exchange when
    the host sets X; Delta set mid-run."""
    params = default_parameters(2).replace(loading="spring", K=100.0, Delta=0.5, ce=0.3)
    fmu = Column(native_builds[2], params, X_start=0.02, theta=(0.4, -0.3))
    fmu.step(0.05, 20)
    X = fmu.real("X")
    lam, _ = fmu.stability()
    reference = library_rightmost(params, X)
    assert abs(lam - reference) <= RTOL * abs(reference)
    assert abs(lam - library_rightmost(params, 0.02)) > 1e3 * RTOL * abs(lam)  # X has moved
    fmu.set(Delta=0.7)
    fmu.step(0.01)
    params = params.replace(Delta=0.7)
    lam, _ = fmu.stability()
    reference = library_rightmost(params, fmu.real("X"))
    assert abs(lam - reference) <= RTOL * abs(reference)
    fmu.close()
    me = Column(native_builds[2], params, X_start=0.02, model_exchange=True)
    for X in (0.02, -0.1, 0.3):
        me.set_X(X)
        lam, _ = me.stability()
        reference = library_rightmost(params, X)
        assert abs(lam - reference) <= RTOL * abs(reference), X
    me.set(K=50.0)
    lam, _ = me.stability()
    reference = library_rightmost(params.replace(K=50.0), 0.3)
    assert abs(lam - reference) <= RTOL * abs(reference)
    me.close()


def test_fmi3_gives_the_values_of_fmi2(native_builds):
    """The same column in FMI 2.0 and 3.0: the same bits, before and after a parameter change."""
    params = default_parameters(2).replace(beta0=0.05, constraint="violin", F=30.0, ctL=0.2)
    two, three = Column(native_builds[2], params), Column(native_builds[3], params)
    assert two.stability() == three.stability()
    two.step(0.01, 3)
    three.step(0.01, 3)
    for fmu in (two, three):
        fmu.set(ci=0.4)
        fmu.step(0.01)
    assert two.stability() == three.stability()
    two.close()
    three.close()


def test_critical_loads_and_margin_in_the_fmu(native_builds):
    """The headline column: its flutter (76.34) and divergence (108.9) loads as outputs, the
    margin F / 76.34, which follows F set mid-run (the loads do not change with F); spring loading
    in Model Exchange: the margin follows X, K (Delta - X) / p_cr, and its derivative along X is
    -K / p_cr."""
    from nhfmu.analysis.stability import critical_loads

    params = default_parameters(2).replace(F=70.0)
    lib = critical_loads(params)
    fmu = Column(native_builds[2], params)
    get = fmu.fmu.getInteger
    assert get([fmu.vr["critical_loads_computed"], fmu.vr["has_flutter_load"]]) == [1, 1]
    assert abs(fmu.real("flutter_load") - lib.flutter) <= RTOL * lib.flutter
    assert abs(fmu.real("divergence_load") - lib.divergence) <= RTOL * lib.divergence
    assert abs(fmu.real("load_margin") - 70.0 / lib.flutter) <= RTOL
    fmu.set(F=80.0)
    fmu.step(0.01)
    assert abs(fmu.real("load_margin") - 80.0 / lib.flutter) <= RTOL
    assert abs(fmu.real("flutter_load") - lib.flutter) <= RTOL * lib.flutter
    fmu.close()
    spring = default_parameters(2).replace(loading="spring", K=100.0, Delta=0.5, ce=0.3)
    p_cr = min(v for v in (lambda c: (c.flutter, c.divergence))(critical_loads(spring)) if v)
    me = Column(native_builds[2], spring, model_exchange=True)
    for X in (0.0, 0.2):
        me.set_X(X)
        assert abs(me.real("load_margin") - 100.0 * (0.5 - X) / p_cr) <= RTOL
    derivative = me.fmu.getDirectionalDerivative([me.vr["load_margin"]], [me.vr["X"]], [1.0])[0]
    assert abs(derivative + 100.0 / p_cr) <= 1e-12 * 100.0 / p_cr
    me.close()


def test_derivatives_along_X_are_those_of_the_outputs(native_builds):
    """Model Exchange, a spring-loaded violin bow with beta0 != 0 (its equilibrium, reaction and
    spectrum move with X): the directional derivatives of growth_rate, growth_frequency and
    load_margin along X equal the central differences of the outputs read at X +- 1e-4 (the
    FMU differences its own analyses at 1e-6: both within ~1e-7 of the derivative's scale, the
    truncation of the wider step), and along theta_1 they are 0."""
    params = default_parameters(2).replace(
        constraint="violin", beta0=0.1, loading="spring", K=100.0, Delta=0.4, ce=0.3
    )
    me = Column(native_builds[2], params, model_exchange=True)
    names = ("growth_rate", "growth_frequency", "load_margin")
    unknowns = [me.vr[n] for n in names]
    X, h = 0.01, 1e-4
    me.set_X(X)
    along_X = me.fmu.getDirectionalDerivative(unknowns, [me.vr["X"]], [1.0])
    along_theta = me.fmu.getDirectionalDerivative(unknowns, [me.vr["theta[1]"]], [1.0])
    me.set_X(X + h)
    ahead = [me.real(n) for n in names]
    me.set_X(X - h)
    behind = [me.real(n) for n in names]
    me.close()
    for name, got, a, b in zip(names, along_X, ahead, behind, strict=True):
        difference = (a - b) / (2 * h)
        assert abs(difference) > 1e-3, name  # each moves with X here
        assert abs(got - difference) <= 1e-6 * max(1.0, abs(difference)), (name, got, difference)
    assert list(along_theta) == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("fmi", (2, 3))
def test_validation_is_clean(native_builds, fmi):
    assert validate_fmu(str(native_builds[fmi])) == []


#: a spring-loaded column beyond its flutter load at X = 0 (p = K Delta = 80 > 76.34): the
#: flutter's growth moves the block, which relieves the spring below the flutter load
BEYOND_FLUTTER = {"loading": "spring", "K": 100.0, "Delta": 0.8, "ce": 0.0}


def test_flags_change_at_events_only_in_model_exchange(native_builds):
    """Model Exchange: stable and stability_trusted are discrete outputs (FMI 2.0, 2.2.7): in
    Continuous-Time Mode they keep the values of the last event while X crosses the boundary
    (growth_rate and the event indicator follow X); Event Mode brings them to the current X;
    the event indicators are those variables, >= 0 exactly where the flag is 1."""
    params = default_parameters(2).replace(BEYOND_FLUTTER)
    me = Column(native_builds[2], params, model_exchange=True)
    vr, fmu = me.vr, me.fmu
    indicators = [vr["stable_indicator"], vr["trusted_indicator"]]

    def flags():
        return fmu.getInteger([vr["stable"], vr["stability_trusted"]])

    assert flags() == [0, 1] and me.real("growth_rate") > 0
    me.set_X(0.1)  # p = 70 below the flutter load: the column at this X is stable
    assert me.real("growth_rate") < 0 and me.real("stable_indicator") > 0
    assert flags() == [0, 1]  # no event yet: the value of the last one
    values = (ctypes.c_double * 2)()
    fmu.getEventIndicators(values, 2)
    assert list(values) == fmu.getReal(indicators) and values[0] > 0
    fmu.enterEventMode()
    assert flags() == [1, 1]  # the event: at the current X
    info = fmu.newDiscreteStates()
    assert not info[0]  # newDiscreteStatesNeeded: one iteration settles them
    fmu.enterContinuousTimeMode()
    me.set_X(0.0)
    assert me.real("stable_indicator") < 0 and flags() == [1, 1]
    state = fmu.getFMUstate()  # the latched flags survive a state's round trip
    fmu.enterEventMode()
    assert flags() == [0, 1]
    fmu.setFMUstate(state)
    assert flags() == [1, 1]
    fmu.freeFMUstate(state)
    me.close()


@pytest.mark.parametrize("fmi", (2, 3))
def test_stable_changes_at_the_state_events_of_an_fmpy_run(native_builds, fmi):
    """fmpy's Model Exchange run (CVode with its event-indicator root finding) of the column
    beyond its flutter load: the block moves the spring's load through the flutter load, stable
    changes, and only at the state events fmpy located (rows off the output grid), where the
    growth rate is 0 to the accuracy of the root finding; FMI 2.0 and 3.0 alike."""
    import fmpy

    params = default_parameters(2).replace(BEYOND_FLUTTER)
    start = {**params.coded(), "theta_start[1]": 0.01}
    dt = 0.5
    result = fmpy.simulate_fmu(
        str(native_builds[fmi]),
        fmi_type="ModelExchange",
        stop_time=25.0,
        output_interval=dt,
        start_values={k: v for k, v in start.items() if k not in ("N",)},
        output=["X", "growth_rate", "stable", "stable_indicator"],
    )
    flips = np.nonzero(np.diff(result["stable"].astype(int)))[0] + 1
    assert len(flips) >= 4, len(flips)  # unstable, relieved, and back: several crossings
    on_grid = np.abs(result["time"] / dt - np.round(result["time"] / dt)) < 1e-9
    assert not on_grid[flips].any(), result["time"][flips]
    assert np.all(np.abs(result["growth_rate"][flips]) < 1e-6), result["growth_rate"][flips]
    sign = result["stable_indicator"] >= 0
    assert np.array_equal(sign[flips], result["stable"][flips].astype(bool))


def test_the_core_api_gives_the_fmu_outputs(cores, native_builds):
    """nh_column_stability_outputs of the core library (what the pythonfmu FMU's slave would call
    through ctypes) gives the native FMU's stability outputs at the same parameters and X, in
    the order of STABILITY_OUTPUTS + CRITICAL_LOAD_OUTPUTS: the same C, bit for bit."""
    from nhfmu.fmu.variables import stability_variables

    names = [v.name for v in stability_variables()]
    lib = cores[2].lib
    lib.nh_column_stability_outputs.restype = ctypes.c_int
    lib.nh_column_stability_outputs.argtypes = [
        ctypes.c_void_p,
        ctypes.c_double,
        ctypes.c_void_p,
        ctypes.c_bool,
        ctypes.c_void_p,
    ]
    for changes, X in (
        ({"F": 70.0}, 0.0),
        ({"loading": "spring", "K": 100.0, "Delta": 0.5, "ce": 0.3}, 0.02),
        ({"constraint": "violin", "beta0": 0.1, "F": 20.0, "ctL": 0.2}, 0.01),
    ):
        params = default_parameters(2).replace(changes)
        handle = cores[2]._handle(params)
        values = (ctypes.c_double * len(names))()
        cached = (ctypes.c_double * len(names))()
        critical = CriticalLoads()
        given = ctypes.byref(critical)
        try:
            assert lib.nh_column_stability_outputs(handle, X, given, False, values) == 0
            # the critical loads given back are taken as they are: a search is not redone
            searched = critical.flutter
            critical.flutter = 2.0 * searched
            assert lib.nh_column_stability_outputs(handle, X, given, True, cached) == 0
        finally:
            lib.nh_column_free(handle)
        assert cached[names.index("flutter_load")] == 2.0 * searched
        assert values[names.index("flutter_load")] == searched
        fmu = Column(native_builds[2], params, X_start=X)
        md = {v.name: v for v in fmu.md.modelVariables}
        given = [
            fmu.real(n) if md[n].type == "Real" else fmu.fmu.getInteger([fmu.vr[n]])[0]
            for n in names
        ]
        fmu.close()
        assert list(values) == given, changes
        assert values[names.index("has_flutter_load")] == 1.0  # the loads are there to compare


def test_the_pythonfmu_fmu_gives_the_native_outputs(fmu_path, native_builds):
    """The pythonfmu column FMU's stability outputs (its compiled core's
    nh_column_stability_outputs through ctypes) equal the native FMU's bit for bit: a dead load
    below and beyond flutter, a spring load as the block moves, a misaligned violin bow; a
    parameter changed between steps updates them from the next step; the modelDescriptions
    declare them alike."""
    from nhfmu.fmu.variables import stability_variables

    names = [v.name for v in stability_variables()]
    ours = {v.name: v for v in read_model_description(str(fmu_path)).modelVariables}
    native = {v.name: v for v in read_model_description(str(native_builds[2])).modelVariables}
    for name in names:
        for attribute in ("valueReference", "type", "causality", "variability", "unit"):
            assert getattr(ours[name], attribute) == getattr(native[name], attribute), name
        assert ours[name].description == native[name].description

    def outputs(fmu):
        return [
            fmu.real(n) if fmu.types[n] == "Real" else fmu.fmu.getInteger([fmu.vr[n]])[0]
            for n in names
        ]

    for changes, X, later in (
        ({"F": 70.0}, 0.0, {"F": 80.0}),
        ({"loading": "spring", "K": 100.0, "Delta": 0.5, "ce": 0.3}, 0.02, {"ci": 0.5}),
        ({"constraint": "violin", "beta0": 0.1, "F": 20.0, "ctL": 0.2}, 0.01, {"F": 30.0}),
    ):
        params = default_parameters(2).replace(changes)
        pair = [Column(path, params, X_start=X) for path in (fmu_path, native_builds[2])]
        first = [outputs(fmu) for fmu in pair]
        assert first[0] == first[1], changes
        assert first[0][names.index("critical_loads_computed")] == 1
        for fmu in pair:
            fmu.step(0.05, 4)
            fmu.set(**later)
            fmu.step(0.05)
        moved = [outputs(fmu) for fmu in pair]
        for fmu in pair:
            fmu.close()
        assert moved[0] == moved[1], (changes, later)
        assert moved[0] != first[0]  # the change reached them


def test_the_reference_stepper_gives_none(fmu_reference_stepper):
    """A pythonfmu FMU built without its compiled core (as without a C compiler) computes no
    stability output: every one 0 (critical_loads_computed = stability_trusted = 0, as its
    descriptions say), with a warning in the log, once."""
    from nhfmu.fmu.variables import stability_variables

    names = [v.name for v in stability_variables()]
    messages = []

    def log(component, instance, status, category, message):
        messages.append(message.decode(errors="replace"))

    libc = ctypes.CDLL(None)
    libc.calloc.restype = ctypes.c_void_p

    md = read_model_description(str(fmu_reference_stepper))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(fmu_reference_stepper)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="reference",
    )
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = logger = fmi2CallbackLoggerTYPE(log)  # noqa: F841 (kept alive)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(libc.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(libc.free)
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    types = {v.name: v.type for v in md.modelVariables}
    for _ in range(2):
        values = [
            fmu.getReal([vr[n]])[0] if types[n] == "Real" else fmu.getInteger([vr[n]])[0]
            for n in names
        ]
        assert values == [0] * len(names)
    fmu.terminate()
    fmu.freeInstance()
    said = [m for m in messages if "stability outputs are not computed" in m]
    assert len(said) == 1, messages


def test_the_pythonfmu_stepper_searches_the_critical_loads_once_per_parameter_set(
    cores, monkeypatch
):
    """CompiledSimulation.stability_outputs (the pythonfmu FMU's) under a spring loading: a moved
    X costs one analysis at the new X with the critical loads kept (the search is not run
    again), values equal to a fresh computation there; a changed parameter searches again."""
    from nhfmu.fmu.stepping.compiled_stepper import load_core
    from nhfmu.fmu.variables import stability_variables

    names = [v.name for v in stability_variables()]
    core = load_core(cores[2].lib._name, 2)
    calls = []
    entry = core.column_stability_outputs

    def recorded(column, X, critical, known, values):
        calls.append(known)
        return entry(column, X, critical, known, values)

    monkeypatch.setattr(core, "column_stability_outputs", recorded)
    params = default_parameters(2).replace(loading="spring", K=100.0, Delta=0.5, ce=0.3)
    sim = CompiledSimulation(core, params)
    first = sim.stability_outputs()
    sim.advance(0.2)
    moved = sim.stability_outputs()
    assert sim.stability_outputs() == moved  # cached at the same X
    assert calls == [False, True]
    X = sim.state_vector()[2]
    assert X != 0.0
    fresh = (ctypes.c_double * len(names))()
    entry(core.column(sim._handle), X, ctypes.byref(CriticalLoads()), False, fresh)
    assert moved == list(fresh)
    assert moved[names.index("growth_rate")] != first[names.index("growth_rate")]
    assert moved[names.index("flutter_load")] == first[names.index("flutter_load")] > 0.0
    sim.set_parameters({"ce": 0.6})
    changed = sim.stability_outputs()
    assert calls == [False, True, False]
    assert changed[names.index("flutter_load")] != first[names.index("flutter_load")]
