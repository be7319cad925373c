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
 * reactions p [N] of the straight column (beta0 = 0 only: for beta0 != 0 the library follows the
 * branch of equilibria, not done here: computed = false), searched as
 * nhfmu.analysis.stability.critical_loads searches them: the first instability bracketed by
 * doubling or halving from min(k_i / l_i) / N (at most NH_CRITICAL_DOUBLINGS times), then
 * NH_CRITICAL_EXTEND more doublings beyond it, each interval scanned on 24 points (N <= 10, else
 * 2), each first crossing refined to 1e-13 relative; searched_to is the reaction up to which. */
/* the critical loads are computed up to this N: checked against the library there; beyond it
 * the library searches long chains on their 8 eigenvalues of smallest modulus (its
 * LOW_SEARCH_N = 33) and this dense search can find another first crossing (N = 20 and 50
 * differ in some cases): not computed (computed = false) rather than different */
#ifndef NH_CRITICAL_MAX_N
#define NH_CRITICAL_MAX_N 10
#endif
#define NH_CRITICAL_DOUBLINGS 30
#define NH_CRITICAL_EXTEND 6
#define NH_CRITICAL_MAX_EVALUATIONS 2000
typedef struct {
    bool computed;
    bool has_flutter, has_divergence;
    double flutter, divergence, searched_to;
    int evaluations;
} NhCriticalLoads;
NH_API bool nh_critical_loads_computed(const NhColumn* column);
NH_API int nh_column_critical_loads(const NhColumn* column, NhCriticalLoads* result);

/* whether the equilibrium and its spectrum depend on X: spring loading, or the violin bow with
 * beta0 != 0 (w depends on X); else X is cyclic */
NH_API bool nh_stability_depends_on_X(const NhColumn* column);
/* the stability at block position X; NH_OK (result->has_equilibrium says whether there is one),
 * NH_FAILED out of memory */
NH_API int nh_column_stability(const NhColumn* column, double X, NhStability* result);

#endif
