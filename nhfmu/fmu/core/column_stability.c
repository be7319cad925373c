#include "column_stability.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "eigen.h"

#define NR (2 * NH_N) /* the reduced states [theta, omega] */

typedef struct {
    ColumnConstants cc; /* the column's, its load parameter moved along the branch */
    /* M, C and K + p G of Eq. (32) on q = [theta, X], then on the hyperplane w . q = 0 */
    double M[NH_NQ * NH_NQ], C[NH_NQ * NH_NQ], Kp[NH_NQ * NH_NQ], S_X[NH_N];
    double Mr[NH_N * NH_N], Cr[NH_N * NH_N], Kr[NH_N * NH_N], L[NH_N * NH_N], work[NH_N * NH_N];
    double newton[NH_N * NH_N], step[NH_N];
    /* the companion matrix, its inverse (whose eigenvalues 1 / lambda carry the small lambda's
     * digits) and their eigenvalues */
    double reduced[NR * NR], balanced[NR * NR], wr[NR], wi[NR], moduli[NR];
    double inverse[NR * NR], balanced_inverse[NR * NR], inverse_wr[NR], inverse_wi[NR];
    double right_hand[NH_N * NR];
    bool taken[NR];
} Scratch;

bool nh_stability_depends_on_X(const NhColumn* column)
{
    const ColumnConstants* cc = nh_column_constants(column);
    return cc->spring || (cc->violin && cc->sin_b != 0.0);
}

static Dual dual_div(Dual a, Dual b)
{
    return (Dual){a.v / b.v, (a.d * b.v - a.v * b.d) / (b.v * b.v)};
}

/* The equilibrium's equations (nhfmu.analysis.equilibria._residual): at rest the generalized
 * force R = -grad V must be p a, the reaction p from the X row, p = R_X / a_X; the residual is
 * R_theta - p a_theta (N values), and p. Along the direction seeded in q (dual numbers). */
static void static_residual(const ColumnConstants* cc, const Dual* q, Dual* residual, Dual* p)
{
    Dual rest[NH_NQ], R[NH_NQ], a[NH_NQ];
    for (int i = 0; i < NH_NQ; i++) rest[i] = (Dual){0.0, 0.0};
    column_lagrange_rhs_dual(cc, q, rest, NULL, R);
    column_constraint_vector_dual(cc, q, a);
    *p = dual_div(R[NH_N], a[NH_N]);
    for (int i = 0; i < NH_N; i++)
        residual[i] = (Dual){R[i].v - p->v * a[i].v, R[i].d - p->d * a[i].v - p->v * a[i].d};
}

/* x <- m^-1 x for the n x count right-hand sides x (row-major) by Gaussian elimination with
 * partial pivoting (m, n x n, overwritten); false where m is singular */
static bool solve_many(int n, double* m, double* x, int count)
{
    for (int k = 0; k < n; k++) {
        int best = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(m[i * n + k]) > fabs(m[best * n + k])) best = i;
        if (m[best * n + k] == 0.0) return false;
        if (best != k) {
            for (int j = 0; j < n; j++) {
                double swap = m[k * n + j];
                m[k * n + j] = m[best * n + j];
                m[best * n + j] = swap;
            }
            for (int j = 0; j < count; j++) {
                double swap = x[k * count + j];
                x[k * count + j] = x[best * count + j];
                x[best * count + j] = swap;
            }
        }
        for (int i = k + 1; i < n; i++) {
            double f = m[i * n + k] / m[k * n + k];
            for (int j = k + 1; j < n; j++) m[i * n + j] -= f * m[k * n + j];
            for (int j = 0; j < count; j++) x[i * count + j] -= f * x[k * count + j];
        }
    }
    for (int i = n - 1; i >= 0; i--)
        for (int c = 0; c < count; c++) {
            double v = x[i * count + c];
            for (int j = i + 1; j < n; j++) v -= m[i * n + j] * x[j * count + c];
            x[i * count + c] = v / m[i * n + i];
        }
    return true;
}

/* Newton's method on the equilibrium's equations at block position X, from theta, at the load
 * in s->cc (the Jacobian exact, by dual numbers); false where it does not converge */
static bool newton(Scratch* s, double X, double* theta)
{
    Dual q[NH_NQ], residual[NH_N], p;
    for (int iteration = 0; iteration < NH_STABILITY_NEWTON; iteration++) {
        for (int j = 0; j < NH_N; j++) {
            for (int i = 0; i < NH_NQ; i++) q[i] = (Dual){i < NH_N ? theta[i] : X, i == j ? 1.0 : 0.0};
            static_residual(&s->cc, q, residual, &p);
            for (int i = 0; i < NH_N; i++) {
                s->newton[i * NH_N + j] = residual[i].d;
                s->step[i] = -residual[i].v;
            }
        }
        if (!solve_many(NH_N, s->newton, s->step, 1)) return false;
        double size = 1.0, change = 0.0;
        for (int i = 0; i < NH_N; i++) {
            if (!isfinite(s->step[i])) return false;
            theta[i] += s->step[i];
            size = fmax(size, fabs(theta[i]));
            change = fmax(change, fabs(s->step[i]));
        }
        if (change > 1.0) return false; /* a jump to another branch: the step was too long */
        if (change <= 1e-13 * size) return true;
    }
    return false;
}

static double* load_of(ColumnConstants* cc)
{
    return cc->spring ? &cc->Delta : &cc->F;
}

/* theta at the column's load, followed from the unloaded column (dead: F = 0; spring: Delta = X,
 * p = 0) as nhfmu.analysis.equilibria._follow_branch follows it; false at a fold */
static bool follow_branch(Scratch* s, double X, double* theta)
{
    double* load = load_of(&s->cc);
    double target = *load, reached = s->cc.spring ? X : 0.0;
    double full = (target - reached) / NH_STABILITY_STEPS, step = full, way = fabs(target - reached);
    double trial[NH_N];
    for (int i = 0; i < NH_N; i++) theta[i] = 0.0;
    while (reached != target) {
        bool near = fabs(target - reached) <= fabs(step) || reached + step == reached;
        double value = near ? target : reached + step;
        *load = value;
        memcpy(trial, theta, sizeof trial);
        if (newton(s, X, trial)) {
            memcpy(theta, trial, sizeof trial);
            reached = value;
            step = fabs(2.0 * step) >= fabs(full) ? full : 2.0 * step;
            continue;
        }
        step /= 2.0;
        if (fabs(step) < NH_STABILITY_MIN_STEP * way || reached + step == reached) return false;
    }
    return true;
}

/* The violin bow's equilibrium at X, explicit (nhfmu.analysis.equilibria.violin_solution): the X
 * equation gives p = P / cos(beta0) for the block load P (F, or K (Delta - X)); the sum of the
 * hinge rows gives k_1 theta_1 = -p (L - X) sin(beta0), rows 1 .. N-1 then theta_2 .. theta_N */
static void violin_solution(const ColumnConstants* cc, double X, double* theta)
{
    double P = cc->spring ? cc->K * (cc->Delta - X) : cc->F, p = P / cc->cos_b;
    theta[0] = -p * (cc->L - X) * cc->sin_b / cc->k[0];
    double d = theta[0];
    for (int i = 0; i + 1 < NH_N; i++) { /* row i + 1 gives d_{i+2} */
        double sin_i = cc->sin_b * cos(theta[i]) - cc->cos_b * sin(theta[i]); /* sin(beta0 - theta_i) */
        d = (cc->k[i] * d + p * cc->l[i] * sin_i) / cc->k[i + 1];
        theta[i + 1] = theta[i] + d;
    }
}

/* P^T A P for P = [I; S_X^T] ((N+1) x N): A on the hyperplane, dX = S_X . dtheta */
static void on_hyperplane(const double* A, const double* S_X, double* out)
{
    for (int i = 0; i < NH_N; i++)
        for (int j = 0; j < NH_N; j++)
            out[i * NH_N + j] = A[i * NH_NQ + j] + S_X[i] * A[NH_N * NH_NQ + j] + A[i * NH_NQ + NH_N] * S_X[j] +
                                S_X[i] * S_X[j] * A[NH_N * NH_NQ + NH_N];
}

/* out = -L^-1 A L^-T (L lower triangular) into the companion matrix's rows N.., columns from
 * `column` */
static void scaled_block(Scratch* s, const double* A, int column)
{
    const double* L = s->L;
    double* W = s->work;
    for (int j = 0; j < NH_N; j++) /* W = L^-1 A, column by column */
        for (int i = 0; i < NH_N; i++) {
            double v = A[i * NH_N + j];
            for (int k = 0; k < i; k++) v -= L[i * NH_N + k] * W[k * NH_N + j];
            W[i * NH_N + j] = v / L[i * NH_N + i];
        }
    for (int i = 0; i < NH_N; i++) /* W L^-T, row by row */
        for (int j = 0; j < NH_N; j++) {
            double v = W[i * NH_N + j];
            for (int k = 0; k < j; k++) v -= L[j * NH_N + k] * W[i * NH_N + k];
            W[i * NH_N + j] = v / L[j * NH_N + j];
        }
    for (int i = 0; i < NH_N; i++)
        for (int j = 0; j < NH_N; j++) s->reduced[(NH_N + i) * NR + column + j] = -W[i * NH_N + j];
}

/* The matrices of Eq. (32) at the equilibrium q (nhfmu.analysis.stability.linear_model): M,
 * C = -dR/dqdot and K + p G = -dR/dq + p da/dq exact by dual numbers, on the hyperplane
 * w . q = 0 (the trivial non-holonomic zero removed exactly), and the reduced system's
 * companion matrix in the coordinates L^T theta, Mr = L L^T (LinearModel.companion) and its
 * inverse [[0, I], [-Kr^-1 Mr, -Kr^-1 Cr]] (the reversed pencil: eigenvalues 1 / lambda).
 * reaction_override (not NaN) replaces the equilibrium's p (the straight column is an
 * equilibrium at every p). False where Mr is not positive definite or w_X = 0. */
static bool linearize(Scratch* s, const double* q, double reaction_override, double* reaction)
{
    Dual qd[NH_NQ], qdot[NH_NQ], R[NH_NQ], a[NH_NQ], residual[NH_N], p;
    for (int i = 0; i < NH_NQ; i++) qd[i] = (Dual){q[i], 0.0};
    static_residual(&s->cc, qd, residual, &p);
    if (!isnan(reaction_override)) p.v = reaction_override; /* the straight column: any p */
    *reaction = p.v;
    for (int j = 0; j < NH_NQ; j++) {
        for (int i = 0; i < NH_NQ; i++) {
            qd[i] = (Dual){q[i], i == j ? 1.0 : 0.0};
            qdot[i] = (Dual){0.0, 0.0};
        }
        column_lagrange_rhs_dual(&s->cc, qd, qdot, NULL, R);
        column_constraint_vector_dual(&s->cc, qd, a);
        for (int i = 0; i < NH_NQ; i++) s->Kp[i * NH_NQ + j] = -R[i].d + p.v * a[i].d;
        if (j == NH_N) /* a's values: w = a(q) */
            for (int i = 0; i < NH_N; i++) s->S_X[i] = -a[i].v / a[NH_N].v;
        for (int i = 0; i < NH_NQ; i++) {
            qd[i] = (Dual){q[i], 0.0};
            qdot[i] = (Dual){0.0, i == j ? 1.0 : 0.0};
        }
        column_lagrange_rhs_dual(&s->cc, qd, qdot, NULL, R);
        for (int i = 0; i < NH_NQ; i++) s->C[i * NH_NQ + j] = -R[i].d;
    }
    column_mass_matrix_real(&s->cc, q, s->M);
    for (int i = 0; i < NH_NQ * NH_NQ; i++)
        if (!isfinite(s->M[i]) || !isfinite(s->C[i]) || !isfinite(s->Kp[i])) return false;
    for (int i = 0; i < NH_N; i++)
        if (!isfinite(s->S_X[i])) return false;
    on_hyperplane(s->M, s->S_X, s->Mr);
    on_hyperplane(s->C, s->S_X, s->Cr);
    on_hyperplane(s->Kp, s->S_X, s->Kr);
    double* L = s->L;
    memcpy(L, s->Mr, sizeof s->Mr);
    for (int j = 0; j < NH_N; j++) { /* Cholesky in place: the lower triangle of L */
        double d = L[j * NH_N + j];
        for (int k = 0; k < j; k++) d -= L[j * NH_N + k] * L[j * NH_N + k];
        if (!(d > 0.0)) return false;
        L[j * NH_N + j] = sqrt(d);
        for (int i = j + 1; i < NH_N; i++) {
            double v = L[i * NH_N + j];
            for (int k = 0; k < j; k++) v -= L[i * NH_N + k] * L[j * NH_N + k];
            L[i * NH_N + j] = v / L[j * NH_N + j];
        }
    }
    memset(s->reduced, 0, sizeof s->reduced);
    for (int i = 0; i < NH_N; i++) s->reduced[i * NR + NH_N + i] = 1.0;
    scaled_block(s, s->Kr, 0);
    scaled_block(s, s->Cr, NH_N);
    return true;
}

static double frobenius(const double* a)
{
    double norm = 0.0;
    for (int i = 0; i < NR * NR; i++) norm = hypot(norm, a[i]);
    return norm;
}

/* The 2N eigenvalues of the companion matrix C (s->reduced, overwritten) into wr, wi. The dense
 * QR's error is absolute, ~ eps ||C||: on a long damped chain, whose internal modes make ||C||
 * huge, it swamps the small eigenvalues, among them the rightmost; as the library takes those
 * from the pencil itself (LinearModel.eigenvalues), each eigenvalue whose error is smaller from
 * the reversed pencil mu^2 Kr + mu Cr + Mr, mu = 1 / lambda (eps ||D|| |lambda|^2 < eps ||C||,
 * D its companion matrix) is taken from there (the nearest of its 1 / mu; `taken` marks them:
 * shift-invert at 0). Where Kr is singular (a fold) the dense values stand. */
static bool spectrum(Scratch* s)
{
    double* C = s->reduced;
    double norm = frobenius(C);
    for (int i = 0; i < NH_N; i++)
        for (int j = 0; j < NH_N; j++) {
            s->work[i * NH_N + j] = s->Kr[i * NH_N + j];
            s->right_hand[i * NR + j] = s->Mr[i * NH_N + j];
            s->right_hand[i * NR + NH_N + j] = s->Cr[i * NH_N + j];
        }
    bool invertible = solve_many(NH_N, s->work, s->right_hand, NR); /* Kr^-1 [Mr, Cr] */
    memset(s->inverse, 0, sizeof s->inverse);
    for (int i = 0; i < NH_N; i++) {
        s->inverse[i * NR + NH_N + i] = 1.0;
        for (int j = 0; j < NR; j++) s->inverse[(NH_N + i) * NR + j] = -s->right_hand[i * NR + j];
    }
    double inverse_norm = frobenius(s->inverse);
    invertible = invertible && isfinite(inverse_norm);
    nh_balance(NR, C);
    memcpy(s->balanced, C, sizeof s->balanced);
    if (!nh_eigenvalues(NR, C, s->wr, s->wi)) return false;
    memset(s->taken, 0, sizeof s->taken);
    if (!invertible) return true;
    nh_balance(NR, s->inverse);
    memcpy(s->balanced_inverse, s->inverse, sizeof s->balanced_inverse);
    if (!nh_eigenvalues(NR, s->inverse, s->inverse_wr, s->inverse_wi)) return true;
    bool used[NR] = {false};
    for (int i = 0; i < NR; i++) {
        double m2 = s->wr[i] * s->wr[i] + s->wi[i] * s->wi[i];
        if (!(inverse_norm * m2 < norm)) continue;
        int best = -1;
        double distance = INFINITY;
        for (int j = 0; j < NR; j++) {
            double mu2 = s->inverse_wr[j] * s->inverse_wr[j] + s->inverse_wi[j] * s->inverse_wi[j];
            if (used[j] || mu2 == 0.0) continue;
            double d = hypot(s->inverse_wr[j] / mu2 - s->wr[i], -s->inverse_wi[j] / mu2 - s->wi[i]);
            if (d < distance) {
                distance = d;
                best = j;
            }
        }
        if (best < 0) continue;
        double mu2 = s->inverse_wr[best] * s->inverse_wr[best] + s->inverse_wi[best] * s->inverse_wi[best];
        used[best] = true;
        s->taken[i] = true;
        s->wr[i] = s->inverse_wr[best] / mu2;
        s->wi[i] = -s->inverse_wi[best] / mu2;
    }
    return true;
}

static int by_value(const void* a, const void* b)
{
    double x = *(const double*)a, y = *(const double*)b;
    return (x > y) - (x < y);
}

int nh_column_stability(const NhColumn* column, double X, NhStability* result)
{
    memset(result, 0, sizeof *result);
    Scratch* s = (Scratch*)calloc(1, sizeof(Scratch));
    if (s == NULL) return NH_FAILED;
    s->cc = *nh_column_constants(column);
    double q[NH_NQ] = {0.0};
    bool found = true; /* beta0 = 0: the straight column */
    if (s->cc.sin_b != 0.0 && s->cc.violin) { /* explicit, polished by Newton's method */
        violin_solution(&s->cc, X, q);
        found = newton(s, X, q);
    } else if (s->cc.sin_b != 0.0) { /* the skate: its branch followed from the unloaded column */
        found = follow_branch(s, X, q);
        s->cc = *nh_column_constants(column);
        found = found && newton(s, X, q); /* polished at the load itself */
    }
    q[NH_N] = X;
    found = found && linearize(s, q, NAN, &result->reaction) && spectrum(s);
    if (!found) {
        free(s);
        memset(result, 0, sizeof *result);
        return NH_OK;
    }
    memcpy(result->theta, q, sizeof result->theta);
    int right = 0;
    for (int i = 0; i < NR; i++) {
        s->moduli[i] = hypot(s->wr[i], s->wi[i]);
        if (s->wr[i] > s->wr[right] || (s->wr[i] == s->wr[right] && s->wi[i] > s->wi[right])) right = i;
    }
    qsort(s->moduli, NR, sizeof(double), by_value);
    double median = NR % 2 ? s->moduli[NR / 2] : 0.5 * (s->moduli[NR / 2 - 1] + s->moduli[NR / 2]);
    result->has_equilibrium = true;
    result->growth_rate = s->wr[right];
    result->growth_frequency = fabs(s->wi[right]);
    result->noise = NH_STABILITY_NOISE * fmax(1.0, median);
    result->stable = !(s->wr[right] > result->noise);
    if (s->taken[right]) { /* from the inverse: the condition of 1 / lambda there */
        double m2 = s->wr[right] * s->wr[right] + s->wi[right] * s->wi[right];
        result->condition = nh_eigenvalue_condition(NR, s->balanced_inverse, s->wr[right] / m2, -s->wi[right] / m2);
    } else {
        result->condition = nh_eigenvalue_condition(NR, s->balanced, s->wr[right], s->wi[right]);
    }
    result->trusted = result->condition * DBL_EPSILON <= NH_STABILITY_TRUST_RTOL;
    free(s);
    return NH_OK;
}

/* --- the critical loads of the straight column (beta0 = 0) ------------------------------------ */
typedef struct {
    Scratch* s;
    double tol; /* the noise level of a growth rate */
    bool damped;
    int evaluations;
} Search;

/* (largest Re of the complex eigenvalues, largest Re of the real ones) at reaction p, as
 * nhfmu.analysis.stability.growth_rates; false where there is no spectrum */
static bool growth_at(Search* search, double p, double* growth)
{
    Scratch* s = search->s;
    double q[NH_NQ] = {0.0}, reaction;
    search->evaluations++;
    if (search->evaluations > NH_CRITICAL_MAX_EVALUATIONS) return false;
    if (!linearize(s, q, p, &reaction) || !spectrum(s)) return false;
    double scale = 1.0;
    for (int i = 0; i < NR; i++) scale = fmax(scale, hypot(s->wr[i], s->wi[i]));
    growth[0] = growth[1] = -scale;
    for (int i = 0; i < NR; i++) {
        bool real = fabs(s->wi[i]) <= 1e-7 * fmax(hypot(s->wr[i], s->wi[i]), 1.0);
        growth[real] = fmax(growth[real], s->wr[i]);
    }
    return true;
}

static bool unstable_at(Search* search, double p, bool* unstable)
{
    double g[2];
    if (!growth_at(search, p, g)) return false;
    *unstable = fmax(g[0], g[1]) > search->tol;
    return true;
}

/* the smallest p of the grid lo + (hi - lo) k / scan where growth[which] exceeds the noise
 * level, refined by bisection to 1e-13 relative (the library: Brent's method to the same
 * tolerance, on the same function): with damping the growth rate passes through 0, without it
 * jumps from 0 to > 0 (then the root of growth - tol). *found false where none; false on failure */
static bool first_crossing(Search* search, int which, double lo, double hi, int scan, bool* found, double* p_cr)
{
    double g[2], prev = lo;
    *found = false;
    for (int k = 1; k <= scan; k++) {
        double p = lo + (hi - lo) * k / scan;
        if (!growth_at(search, p, g)) return false;
        if (g[which] > search->tol) {
            double g_prev[2];
            if (!growth_at(search, prev, g_prev)) return false;
            double offset = search->damped && g_prev[which] < 0.0 ? 0.0 : search->tol;
            double a = prev, b = p;
            while (b - a > 1e-13 * fmax(1.0, fabs(b))) {
                double mid = 0.5 * (a + b);
                if (!growth_at(search, mid, g)) return false;
                if (g[which] - offset > 0.0) b = mid;
                else a = mid;
            }
            *found = true;
            *p_cr = 0.5 * (a + b);
            return true;
        }
        prev = p;
    }
    return true;
}

bool nh_critical_loads_computed(const NhColumn* column)
{
    return NH_N <= NH_CRITICAL_MAX_N && nh_column_constants(column)->sin_b == 0.0;
}

int nh_column_critical_loads(const NhColumn* column, NhCriticalLoads* result)
{
    memset(result, 0, sizeof *result);
    if (!nh_critical_loads_computed(column)) return NH_OK;
    Search search = {(Scratch*)calloc(1, sizeof(Scratch)), 0.0, false, 0};
    if (search.s == NULL) return NH_FAILED;
    Scratch* s = search.s;
    s->cc = *nh_column_constants(column);
    double g[2];
    bool ok = growth_at(&search, 0.0, g);
    if (ok) { /* the noise level: 1e-10 of the median eigenvalue modulus at p = 0 */
        for (int i = 0; i < NR; i++) s->moduli[i] = hypot(s->wr[i], s->wi[i]);
        qsort(s->moduli, NR, sizeof(double), by_value);
        double median = NR % 2 ? s->moduli[NR / 2] : 0.5 * (s->moduli[NR / 2 - 1] + s->moduli[NR / 2]);
        search.tol = NH_STABILITY_NOISE * fmax(1.0, median);
        for (int i = 0; i < NH_NQ * NH_NQ; i++) search.damped = search.damped || s->C[i] != 0.0;
    }
    /* the bracket of the first instability from the Euler-like scale min(k_i / l_i) / N */
    double scale = INFINITY;
    for (int i = 0; i < NH_N; i++) scale = fmin(scale, s->cc.k[i] / s->cc.l[i]);
    scale /= NH_N;
    double hi = scale;
    bool unstable = false;
    ok = ok && unstable_at(&search, hi, &unstable);
    if (ok && unstable) {
        bool below = true;
        while (ok && hi > scale * ldexp(1.0, -NH_CRITICAL_DOUBLINGS) && (ok = unstable_at(&search, hi / 2, &below)) && below)
            hi /= 2;
    } else {
        while (ok && hi < scale * ldexp(1.0, NH_CRITICAL_DOUBLINGS) && !unstable) {
            hi *= 2;
            ok = unstable_at(&search, hi, &unstable);
        }
    }
    int scan = NH_N <= 10 ? 24 : 2;
    bool found[2] = {false, false};
    double loads[2] = {0.0, 0.0}, searched = 0.0;
    for (int interval = -1; ok && interval < NH_CRITICAL_EXTEND; interval++) {
        double lo = interval < 0 ? (scan <= 2 ? hi / 2 : 0.0) : hi * ldexp(1.0, interval);
        double top = interval < 0 ? hi : hi * ldexp(1.0, interval + 1);
        for (int which = 0; which < 2 && ok; which++)
            if (!found[which]) ok = first_crossing(&search, which, lo, top, scan, &found[which], &loads[which]);
        searched = top;
        if (found[0] && found[1]) break;
    }
    free(s);
    result->evaluations = search.evaluations;
    if (!ok) return NH_OK; /* no spectrum somewhere, or the evaluations spent: not available */
    result->computed = true;
    result->has_flutter = found[0];
    result->flutter = loads[0];
    result->has_divergence = found[1];
    result->divergence = loads[1];
    result->searched_to = searched;
    return NH_OK;
}
