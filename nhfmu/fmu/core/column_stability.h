/* The column's linear stability at its equilibrium, computed in C (the FMU's stability outputs):
 * the equilibrium at a block position X (the straight column for beta0 = 0; for beta0 != 0 the
 * branch of equilibria followed from the unloaded column by Newton's method, as
 * nhfmu.analysis.equilibria.equilibrium follows it), the exact Jacobian of the motion there
 * (dual numbers), reduced to the 2N states of the hyperplane w . q = 0 (the trivial
 * non-holonomic zero eigenvalue removed exactly), and its rightmost eigenvalue (eigen.h). The
 * inputs (F_in, torque) take no part: this is the column of its parameters alone. */
#ifndef NH_COLUMN_STABILITY_H
#define NH_COLUMN_STABILITY_H

#include <stdbool.h>

#include "column_core.h"
#include "nh_common.h"

/* the rightmost eigenvalue counts as trusted where its relative condition number times eps is
 * at most this (its relative error, up to the QR's backward error constant) */
#define NH_STABILITY_TRUST_RTOL 1e-11
/* a growth rate counts as positive above this fraction of the median eigenvalue modulus (at
 * least 1 /s), as nhfmu.analysis.stability decides */
#define NH_STABILITY_NOISE 1e-10
/* the continuation of the branch of equilibria (beta0 != 0): steps from the unloaded column,
 * halved where Newton's method fails, down to this fraction of the way (a fold: no equilibrium) */
#define NH_STABILITY_STEPS 40
#define NH_STABILITY_MIN_STEP 1e-9
#define NH_STABILITY_NEWTON 30
/* Newton's method moving a hinge by more than this [rad] from its start has left the branch (near
 * a fold it would land on another one): the continuation's step is halved */
#ifndef NH_STABILITY_MAX_MOVE
#define NH_STABILITY_MAX_MOVE 0.1
#endif

typedef struct {
    bool has_equilibrium; /* false: no equilibrium at the load (beyond a fold) or no spectrum */
    double growth_rate;   /* real part of the rightmost eigenvalue [1/s] */
    double growth_frequency; /* its imaginary part, >= 0 [rad/s] */
    bool stable;          /* no growth rate above the noise level */
    bool trusted;         /* condition * eps <= NH_STABILITY_TRUST_RTOL */
    double condition;     /* the relative condition number of the rightmost eigenvalue */
    double theta[NH_N];   /* the equilibrium's rotations */
    double reaction;      /* and its reaction p */
    double noise;         /* the growth rate above which it is unstable (NH_STABILITY_NOISE) */
} NhStability;

/* The first flutter (a complex pair crossing to Re > 0) and divergence (a real eigenvalue > 0)
 * reactions p [N] of the column's equilibrium branch at X = 0, searched as
 * nhfmu.analysis.stability.critical_loads searches them: the load parameter s (the reaction p
 * on the straight column; for beta0 != 0 F or Delta, the branch of equilibria followed from the
 * unloaded column by continuation, each step by the chord method or else Newton's method on the
 * core's residual, the violin bow's explicit) grows from 0; the first instability bracketed by
 * doubling or halving from min(k_i / l_i) / N (over K for Delta; at most NH_CRITICAL_DOUBLINGS
 * times), then NH_CRITICAL_EXTEND more doublings beyond it, each interval scanned on 24 points
 * (N <= 10, else 2), each first crossing refined to 1e-13 relative; where the branch ends (a
 * fold) the search stops there. From N = NH_LOW_SEARCH_N on the search follows the NH_SEARCH_COUNT eigenvalues
 * of smallest modulus (nh_column_low_spectrum: no dense QR of the 2N x 2N companion), and runs
 * again on all of them where another eigenvalue of the whole (dense) spectrum grows at the
 * flutter load found. searched_to is the block load P (F, or K Delta) up to which; computed
 * false where the evaluations are spent or no spectrum is found. */
#define NH_CRITICAL_DOUBLINGS 30
#define NH_CRITICAL_EXTEND 6
#define NH_CRITICAL_MAX_EVALUATIONS 2000
#define NH_LOW_SEARCH_N 33
#define NH_SEARCH_COUNT 8
typedef struct {
    bool computed;
    bool has_flutter, has_divergence;
    double flutter, divergence, searched_to;
    int evaluations;
} NhCriticalLoads;
NH_API int nh_column_critical_loads(const NhColumn* column, NhCriticalLoads* result);
/* The low end of the spectrum as that search takes it from NH_LOW_SEARCH_N on, at load value s
 * of its load parameter: the NH_SEARCH_COUNT eigenvalues of smallest modulus (complex pairs
 * whole: room for NH_SEARCH_COUNT + 1) into wr, wi by Arnoldi's method on the reversed companion
 * (shift-invert at 0), each converged to a residual of eps |1 / lambda|. The count; 0 where there
 * is no equilibrium, Kr is singular or the Krylov space reaches its largest size unconverged
 * (the search then takes the dense spectrum). For the tests. */
NH_API int nh_column_low_spectrum(const NhColumn* column, double s, double* wr, double* wi);

/* whether the equilibrium and its spectrum depend on X: spring loading, or the violin bow with
 * beta0 != 0 (w depends on X); else X is cyclic */
NH_API bool nh_stability_depends_on_X(const NhColumn* column);
/* the stability at block position X; NH_OK (result->has_equilibrium says whether there is one),
 * NH_FAILED out of memory */
NH_API int nh_column_stability(const NhColumn* column, double X, NhStability* result);

/* the nearer of the critical loads found, or 0 */
NH_API double nh_nearer_critical_load(const NhCriticalLoads* critical);
/* load_margin: the reaction of the equilibrium over the nearer critical load found (0 where
 * there is none, or no equilibrium) */
NH_API double nh_load_margin(const NhStability* stability, const NhCriticalLoads* critical);

/* The stability outputs of an FMU at block position X, in the order of nhfmu.fmu.variables'
 * STABILITY_OUTPUTS then CRITICAL_LOAD_OUTPUTS (growth_rate, growth_frequency, stable,
 * stability_trusted, critical_loads_computed, flutter_load, has_flutter_load, divergence_load,
 * has_divergence_load, critical_loads_searched_to, load_margin; the flags 0 or 1), the values the
 * native FMU gives (Co-Simulation, or Model Exchange in Event Mode), for an FMU of another
 * make (the pythonfmu FMU's slave, through ctypes). The critical loads are the caller's cache:
 * searched into *critical where critical_known is false (after a parameter change), taken from
 * it otherwise, so that a moved X costs one analysis, not a search. NH_OK, NH_FAILED out of
 * memory. */
#define NH_STABILITY_VALUES 11
NH_API int nh_column_stability_outputs(const NhColumn* column, double X, NhCriticalLoads* critical,
                                       bool critical_known, double* values);

#endif
