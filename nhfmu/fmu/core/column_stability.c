#include "column_stability.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "eigen.h"

#define NR (2 * NH_N) /* the reduced states [theta, omega] */
/* the low end of the spectrum by Arnoldi's method: the largest Krylov space (below 2N), the
 * first one tried, and the step between the tries */
#define KRYLOV_MAX (NR - 1 < 96 ? NR - 1 : 96)
#define KRYLOV_FIRST 24
#define KRYLOV_MIN 12
#define KRYLOV_STEP 4
/* a Ritz value converged where its residual is at most this times its modulus */
#define NH_KRYLOV_RTOL DBL_EPSILON

typedef struct {
    ColumnConstants cc; /* the column's, its load parameter moved along the branch */
    /* M, C and K + p G of Eq. (32) on q = [theta, X], then on the hyperplane w . q = 0 */
    double M[NH_NQ * NH_NQ], C[NH_NQ * NH_NQ], Kp[NH_NQ * NH_NQ], S_X[NH_N];
    double Mr[NH_N * NH_N], Cr[NH_N * NH_N], Kr[NH_N * NH_N], L[NH_N * NH_N], work[NH_N * NH_N];
    double newton[NH_N * NH_N], step[NH_N];
    int newton_pivot[NH_N];
    Dual constraint_rows[NH_NQ * NH_NQ], damping_rows[NH_NQ * NH_NQ]; /* a and C qdot along each direction */
    /* the companion matrix, its inverse (whose eigenvalues 1 / lambda carry the small lambda's
     * digits) and their eigenvalues */
    double reduced[NR * NR], balanced[NR * NR], wr[NR], wi[NR], moduli[NR];
    double inverse[NR * NR], balanced_inverse[NR * NR], inverse_wr[NR], inverse_wi[NR];
    double right_hand[NH_N * NR];
    bool taken[NR];
    int count; /* the eigenvalues in wr, wi: all NR, or the low end's (low_spectrum) */
    /* the low end: Kr's LU factors, Arnoldi's basis and Hessenberg matrix on the reversed
     * companion, its Ritz values; the size at which the last one converged, where the next one
     * looks first */
    double factor[NH_N * NH_N], pencil_top[NH_N];
    int pivot[NH_N];
    double basis[(KRYLOV_MAX + 1) * NR], hessenberg[(KRYLOV_MAX + 1) * KRYLOV_MAX];
    double coefficients[KRYLOV_MAX], ritz[KRYLOV_MAX * KRYLOV_MAX], ritz_wr[KRYLOV_MAX], ritz_wi[KRYLOV_MAX];
    int krylov_size;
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
 * R_theta - p a_theta (N values), and p. Along the direction seeded in q (dual numbers), a(q)
 * along it (a row of column_constraint_jacobian_dual). */
static void static_residual(const ColumnConstants* cc, const Dual* q, const Dual* a, Dual* residual, Dual* p)
{
    Dual R[NH_NQ];
    column_static_force_dual(cc, q, R);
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

/* a . b over n entries, in four interleaved partial sums (independent additions: the loops of
 * the low end are bound by the latency of one running sum otherwise) */
static double dot(const double* a, const double* b, int n)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int k = 0;
    for (; k + 3 < n; k += 4) {
        s0 += a[k] * b[k];
        s1 += a[k + 1] * b[k + 1];
        s2 += a[k + 2] * b[k + 2];
        s3 += a[k + 3] * b[k + 3];
    }
    for (; k < n; k++) s0 += a[k] * b[k];
    return (s0 + s1) + (s2 + s3);
}

/* m = P^T L U in place (N x N, partial pivoting, row k swapped with pivot[k]); false where a
 * pivot is not above floor */
static bool lu_factor(double* m, int* pivot, double floor)
{
    for (int k = 0; k < NH_N; k++) {
        int best = k;
        for (int i = k + 1; i < NH_N; i++)
            if (fabs(m[i * NH_N + k]) > fabs(m[best * NH_N + k])) best = i;
        pivot[k] = best;
        if (best != k)
            for (int j = 0; j < NH_N; j++) {
                double swap = m[k * NH_N + j];
                m[k * NH_N + j] = m[best * NH_N + j];
                m[best * NH_N + j] = swap;
            }
        if (!(fabs(m[k * NH_N + k]) > floor)) return false;
        for (int i = k + 1; i < NH_N; i++) {
            double f = m[i * NH_N + k] /= m[k * NH_N + k];
            for (int j = k + 1; j < NH_N; j++) m[i * NH_N + j] -= f * m[k * NH_N + j];
        }
    }
    return true;
}

/* x <- m^-1 x with the factors of lu_factor */
static void lu_solve(const double* m, const int* pivot, double* x)
{
    for (int k = 0; k < NH_N; k++) {
        double swap = x[k];
        x[k] = x[pivot[k]];
        x[pivot[k]] = swap;
    }
    for (int i = 0; i < NH_N; i++) x[i] -= dot(m + i * NH_N, x, i);
    for (int i = NH_N - 1; i >= 0; i--)
        x[i] = (x[i] - dot(m + i * NH_N + i + 1, x + i + 1, NH_N - 1 - i)) / m[i * NH_N + i];
}

enum { STEP_FAILED, STEP_CONVERGED, STEP_GOES_ON };

/* theta += step for Newton's and the chord method: failed where the step is not finite or the
 * iteration has moved a hinge by more than NH_STABILITY_MAX_MOVE in all (a jump to another branch:
 * the continuation's step was too long), converged where the step is below 1e-13 of theta */
static int take_step(const double* step, double* theta, double* moved, double* change)
{
    double size = 1.0;
    *change = 0.0;
    for (int i = 0; i < NH_N; i++) {
        if (!isfinite(step[i])) return STEP_FAILED;
        theta[i] += step[i];
        size = fmax(size, fabs(theta[i]));
        *change = fmax(*change, fabs(step[i]));
    }
    *moved += *change;
    if (*moved > NH_STABILITY_MAX_MOVE) return STEP_FAILED;
    return *change <= 1e-13 * size ? STEP_CONVERGED : STEP_GOES_ON;
}

/* Newton's method on the equilibrium's equations at block position X, from theta, at the load
 * in s->cc (the Jacobian exact, by dual numbers); false where it does not converge */
static bool newton(Scratch* s, double X, double* theta)
{
    Dual q[NH_NQ], residual[NH_N], p;
    double moved = 0.0;
    for (int iteration = 0; iteration < NH_STABILITY_NEWTON; iteration++) {
        double at[NH_NQ];
        for (int i = 0; i < NH_NQ; i++) at[i] = i < NH_N ? theta[i] : X;
        column_constraint_jacobian_dual(&s->cc, at, s->constraint_rows);
        for (int j = 0; j < NH_N; j++) {
            for (int i = 0; i < NH_NQ; i++) q[i] = (Dual){at[i], i == j ? 1.0 : 0.0};
            static_residual(&s->cc, q, s->constraint_rows + j * NH_NQ, residual, &p);
            for (int i = 0; i < NH_N; i++) {
                s->newton[i * NH_N + j] = residual[i].d;
                s->step[i] = -residual[i].v;
            }
        }
        if (!solve_many(NH_N, s->newton, s->step, 1)) return false;
        double change;
        int verdict = take_step(s->step, theta, &moved, &change);
        if (verdict != STEP_GOES_ON) return verdict == STEP_CONVERGED;
    }
    return false;
}

/* Newton's method with a Jacobian kept (the chord method), for the continuation of the
 * critical loads' search, whose steps start close to the solution: the Jacobian at the start
 * (fresh) or the one of an earlier call (a step before on the branch; s->newton, factored), each
 * iteration then one residual and two triangular solves instead of N directional derivatives and
 * an LU. The limits of newton(), and false as soon as a step does not shrink to half the one
 * before: the caller then tries a fresh Jacobian, then newton(), whose verdict stands. */
static bool chord(Scratch* s, double X, double* theta, bool fresh)
{
    Dual q[NH_NQ], a[NH_NQ], residual[NH_N], p;
    double moved = 0.0, previous = INFINITY;
    for (int iteration = 0; iteration < NH_STABILITY_NEWTON; iteration++) {
        double at[NH_NQ];
        for (int i = 0; i < NH_NQ; i++) at[i] = i < NH_N ? theta[i] : X;
        if (iteration == 0 && fresh) {
            column_constraint_jacobian_dual(&s->cc, at, s->constraint_rows);
            for (int j = 0; j < NH_N; j++) {
                for (int i = 0; i < NH_NQ; i++) q[i] = (Dual){at[i], i == j ? 1.0 : 0.0};
                static_residual(&s->cc, q, s->constraint_rows + j * NH_NQ, residual, &p);
                for (int i = 0; i < NH_N; i++) s->newton[i * NH_N + j] = residual[i].d;
            }
            if (!lu_factor(s->newton, s->newton_pivot, 0.0)) return false;
        } else {
            for (int i = 0; i < NH_NQ; i++) q[i] = (Dual){at[i], 0.0};
            column_constraint_vector_dual(&s->cc, q, a);
            static_residual(&s->cc, q, a, residual, &p);
        }
        for (int i = 0; i < NH_N; i++) s->step[i] = -residual[i].v;
        lu_solve(s->newton, s->newton_pivot, s->step);
        double change;
        int verdict = take_step(s->step, theta, &moved, &change);
        if (verdict != STEP_GOES_ON) return verdict == STEP_CONVERGED;
        if (!(change <= 0.5 * previous)) return false;
        previous = change;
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
 * w . q = 0 (the trivial non-holonomic zero removed exactly), and Mr = L L^T.
 * reaction_override (not NaN) replaces the equilibrium's p (the straight column is an
 * equilibrium at every p). False where Mr is not positive definite or w_X = 0. */
static bool linearize(Scratch* s, const double* q, double reaction_override, double* reaction)
{
    Dual qd[NH_NQ], R[NH_NQ], residual[NH_N], p;
    const Dual* rows = s->constraint_rows;
    column_constraint_jacobian_dual(&s->cc, q, s->constraint_rows);
    column_damping_jacobian_dual(&s->cc, q, s->damping_rows);
    for (int i = 0; i < NH_NQ; i++) qd[i] = (Dual){q[i], 0.0};
    static_residual(&s->cc, qd, rows, residual, &p); /* its values: p (a's from any row) */
    if (!isnan(reaction_override)) p.v = reaction_override; /* the straight column: any p */
    *reaction = p.v;
    for (int j = 0; j < NH_NQ; j++) { /* at rest h and C qdot vanish: R is -grad V, C = d(C qdot)/dqdot */
        const Dual* a = rows + j * NH_NQ;
        for (int i = 0; i < NH_NQ; i++) qd[i] = (Dual){q[i], i == j ? 1.0 : 0.0};
        column_static_force_dual(&s->cc, qd, R);
        for (int i = 0; i < NH_NQ; i++) s->Kp[i * NH_NQ + j] = -R[i].d + p.v * a[i].d;
        if (j == NH_N) /* a's values: w = a(q) */
            for (int i = 0; i < NH_N; i++) s->S_X[i] = -a[i].v / a[NH_N].v;
        for (int i = 0; i < NH_NQ; i++) s->C[i * NH_NQ + j] = s->damping_rows[j * NH_NQ + i].d;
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
    return true;
}

/* the companion matrix in the coordinates L^T theta (LinearModel.companion) into s->reduced */
static void companion(Scratch* s)
{
    memset(s->reduced, 0, sizeof s->reduced);
    for (int i = 0; i < NH_N; i++) s->reduced[i * NR + NH_N + i] = 1.0;
    scaled_block(s, s->Kr, 0);
    scaled_block(s, s->Cr, NH_N);
}

static double frobenius(const double* a)
{
    return nh_norm((size_t)NR * NR, a);
}

/* The 2N eigenvalues of the companion matrix C (s->reduced) into wr, wi. The dense
 * QR's error is absolute, ~ eps ||C||: on a long damped chain, whose internal modes make ||C||
 * huge, it swamps the small eigenvalues, among them the rightmost; as the library takes those
 * from the pencil itself (LinearModel.eigenvalues), each eigenvalue whose error is smaller from
 * the reversed pencil mu^2 Kr + mu Cr + Mr, mu = 1 / lambda (eps ||D|| |lambda|^2 < eps ||C||,
 * D its companion matrix) is taken from there (the nearest of its 1 / mu; `taken` marks them:
 * shift-invert at 0), where the dense value's error bound eps ||C|| / |lambda| exceeds
 * NH_DENSE_RTOL, as the library's DENSE_RTOL decides (else it is as good as needed, and a short
 * chain pays no second QR). Where Kr is singular (a fold) the dense values stand. */
#define NH_DENSE_RTOL 1e-13
static bool spectrum(Scratch* s)
{
    double* C = s->reduced;
    companion(s);
    s->count = NR;
    double norm = frobenius(C);
    nh_balance(NR, C);
    memcpy(s->balanced, C, sizeof s->balanced);
    if (!nh_eigenvalues(NR, C, s->wr, s->wi)) return false;
    memset(s->taken, 0, sizeof s->taken);
    bool wanted = false; /* an eigenvalue whose dense error eps ||C|| exceeds NH_DENSE_RTOL of it */
    for (int i = 0; i < NR; i++) wanted = wanted || DBL_EPSILON * norm > NH_DENSE_RTOL * hypot(s->wr[i], s->wi[i]);
    if (!wanted) return true;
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
    if (!invertible) return true;
    nh_balance(NR, s->inverse);
    memcpy(s->balanced_inverse, s->inverse, sizeof s->balanced_inverse);
    if (!nh_eigenvalues(NR, s->inverse, s->inverse_wr, s->inverse_wi)) return true;
    bool used[NR] = {false};
    for (int i = 0; i < NR; i++) {
        double m2 = s->wr[i] * s->wr[i] + s->wi[i] * s->wi[i];
        if (!(inverse_norm * m2 < norm) || !(DBL_EPSILON * norm > NH_DENSE_RTOL * sqrt(m2))) continue;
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

/* --- the low end of the spectrum, for the search from NH_LOW_SEARCH_N on --------------------- */
/* Kr = P^T L U into s->factor, s->pivot; false where a pivot is not above 1e-14 max |Kr| (Kr
 * singular: a fold, or the divergence load itself), where the library refuses it too */
static bool factor_stiffness(Scratch* s)
{
    memcpy(s->factor, s->Kr, sizeof s->factor);
    double largest = 0.0;
    for (int i = 0; i < NH_N * NH_N; i++) largest = fmax(largest, fabs(s->factor[i]));
    return lu_factor(s->factor, s->pivot, 1e-14 * largest);
}

/* out = D^-1 B D y for the reversed companion B = [[0, I], [-Kr^-1 Mr, -Kr^-1 Cr]] (eigenvalues
 * mu = 1 / lambda, eigenvectors [x, mu x]) and D = diag(scale I, I): O(N^2), no matrix formed */
static void reversed_companion(Scratch* s, double scale, const double* y, double* out)
{
    const double *top = y, *bottom = y + NH_N;
    double* lower = out + NH_N;
    for (int j = 0; j < NH_N; j++) s->pencil_top[j] = scale * top[j];
    for (int i = 0; i < NH_N; i++)
        lower[i] = dot(s->Mr + i * NH_N, s->pencil_top, NH_N) + dot(s->Cr + i * NH_N, bottom, NH_N);
    lu_solve(s->factor, s->pivot, lower);
    for (int i = 0; i < NH_N; i++) {
        out[i] = bottom[i] / scale;
        lower[i] = -lower[i];
    }
}

/* Whether the NH_SEARCH_COUNT Ritz values of largest modulus of Arnoldi's m steps (complex pairs
 * whole) have converged: each one's residual |h_{m+1,m}| |y_m| (y its eigenvector of H_m, unit
 * length) at most NH_KRYLOV_RTOL |mu|, i.e. mu an eigenvalue of B + E with ||E|| that small, as
 * ARPACK accepts it at tol = 0 (the library's). If so, their lambda = 1 / mu into wr, wi. */
static bool ritz_converged(Scratch* s, int m)
{
    const double* H = s->hessenberg;
    for (int i = 0; i < m; i++)
        for (int j = 0; j < m; j++) s->ritz[i * m + j] = j >= i - 1 ? H[i * KRYLOV_MAX + j] : 0.0;
    if (!nh_hessenberg_eigenvalues(m, s->ritz, s->ritz_wr, s->ritz_wi)) return false;
    bool chosen[KRYLOV_MAX] = {false};
    for (int c = 0; c < NH_SEARCH_COUNT && c < m; c++) {
        int best = -1;
        for (int i = 0; i < m; i++)
            if (!chosen[i] && (best < 0 || hypot(s->ritz_wr[i], s->ritz_wi[i]) >
                                               hypot(s->ritz_wr[best], s->ritz_wi[best])))
                best = i;
        chosen[best] = true;
    }
    for (int i = 0; i < m; i++) /* the conjugate of a chosen complex value, where left out */
        if (chosen[i] && s->ritz_wi[i] != 0.0)
            for (int j = 0; j < m; j++)
                if (!chosen[j] && s->ritz_wr[j] == s->ritz_wr[i] && s->ritz_wi[j] == -s->ritz_wi[i]) chosen[j] = true;
    /* the residuals from the smallest |mu| up, which converge last: an unconverged space is
     * known at its first check */
    double next = H[m * KRYLOV_MAX + m - 1];
    bool checked[KRYLOV_MAX] = {false};
    for (int c = 0; c < m; c++) {
        int low = -1;
        for (int i = 0; i < m; i++)
            if (chosen[i] && !checked[i] && (low < 0 || hypot(s->ritz_wr[i], s->ritz_wi[i]) <
                                                            hypot(s->ritz_wr[low], s->ritz_wi[low])))
                low = i;
        if (low < 0) break;
        checked[low] = true;
        double mu_re = s->ritz_wr[low], mu_im = s->ritz_wi[low], mu = hypot(mu_re, mu_im);
        if (mu_im < 0.0) continue; /* a pair's residual once */
        double tail = nh_hessenberg_eigenvector_tail(m, H, KRYLOV_MAX, mu_re, mu_im);
        if (!(next * tail <= NH_KRYLOV_RTOL * mu) || !(mu > 0.0)) return false;
    }
    s->count = 0;
    for (int i = 0; i < m; i++) {
        if (!chosen[i]) continue;
        double mu2 = s->ritz_wr[i] * s->ritz_wr[i] + s->ritz_wi[i] * s->ritz_wi[i];
        s->wr[s->count] = s->ritz_wr[i] / mu2;
        s->wi[s->count] = -s->ritz_wi[i] / mu2;
        s->count++;
    }
    return true;
}

/* The NH_SEARCH_COUNT eigenvalues of smallest modulus (complex pairs whole) into wr, wi
 * (s->count of them), as the library's QuadraticPencil.low_eigenvalues takes them: the largest
 * mu = 1 / lambda of the reversed companion by Arnoldi's method (shift-invert at 0; one LU of Kr,
 * each step O(N^2), no 2N x 2N matrix formed), the Krylov space grown by KRYLOV_STEP from the size
 * the last spectrum needed until its Ritz values converge. The two blocks of the states scaled
 * by a power of 2 (exact) so that an eigenvector's [x, mu x] has blocks of like size. False where
 * Kr is singular or the space reaches KRYLOV_MAX unconverged: then the dense spectrum. */
static bool low_spectrum(Scratch* s)
{
    if (!factor_stiffness(s)) return false;
    double mass = 0.0, stiffness = 0.0;
    for (int i = 0; i < NH_N * NH_N; i++) {
        mass += s->Mr[i] * s->Mr[i];
        stiffness += s->Kr[i] * s->Kr[i];
    }
    double ratio = stiffness / mass, scale = 1.0; /* sqrt(||Kr|| / ||Mr||) ~ 1 / |mu| */
    if (isfinite(ratio) && ratio > 0.0) scale = ldexp(1.0, (int)lround(0.25 * log2(ratio)));
    double *V = s->basis, *H = s->hessenberg;
    memset(H, 0, sizeof s->hessenberg);
    /* a fixed, generic start: results do not vary between runs */
    for (int i = 0; i < NR; i++) V[i] = cos(1.0 + 7.0 * i);
    double norm = sqrt(dot(V, V, NR));
    for (int i = 0; i < NR; i++) V[i] /= norm;
    int first = s->krylov_size ? s->krylov_size : KRYLOV_FIRST, check = first < KRYLOV_MAX ? first : KRYLOV_MAX;
    for (int j = 0; j < KRYLOV_MAX; j++) {
        double* w = V + (j + 1) * NR;
        reversed_companion(s, scale, V + j * NR, w);
        for (int pass = 0; pass < 2; pass++) { /* classical Gram-Schmidt, twice: orthogonal to rounding */
            for (int i = 0; i <= j; i++) s->coefficients[i] = dot(V + i * NR, w, NR);
            for (int i = 0; i <= j; i++) {
                for (int k = 0; k < NR; k++) w[k] -= s->coefficients[i] * V[i * NR + k];
                H[i * KRYLOV_MAX + j] += s->coefficients[i];
            }
        }
        double h = sqrt(dot(w, w, NR));
        if (!(h > 0.0) || !isfinite(h)) return false; /* an invariant subspace, or overflow */
        H[(j + 1) * KRYLOV_MAX + j] = h;
        for (int k = 0; k < NR; k++) w[k] /= h;
        int m = j + 1;
        if (m < check) continue;
        if (ritz_converged(s, m)) {
            /* the next spectrum, at a nearby load, first tries a smaller space where this one
             * converged at its first try */
            s->krylov_size = m == first && m - KRYLOV_STEP >= KRYLOV_MIN ? m - KRYLOV_STEP : m;
            return true;
        }
        check = m + KRYLOV_STEP < KRYLOV_MAX ? m + KRYLOV_STEP : KRYLOV_MAX;
    }
    return false;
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

/* --- the critical loads ------------------------------------------------------------------ */
/* The search of nhfmu.analysis.stability.critical_loads: the load parameter s grows from 0 (the
 * straight column: the reaction p; beta0 != 0: F or Delta, the spectrum at the equilibrium at
 * X = 0 of the branch followed from the unloaded column) */
typedef struct {
    double s, theta[NH_N];
} BranchPoint;

typedef struct {
    Scratch* s;
    const ColumnConstants* column; /* the column's own constants */
    bool straight, low;
    double tol; /* the noise level of a growth rate */
    bool damped;
    int evaluations;
    /* beta0 != 0: the points reached on the branch (each load continued from the nearest one
     * below it) and, once met, its end: no equilibrium from end_beyond on */
    BranchPoint* branch;
    int n_branch, branch_capacity;
    bool has_end;
    double end_reached, end_beyond;
} Search;

static bool remember(Search* search, double s, const double* theta)
{
    if (search->n_branch == search->branch_capacity) {
        int capacity = search->branch_capacity ? 2 * search->branch_capacity : 64;
        BranchPoint* grown = (BranchPoint*)realloc(search->branch, (size_t)capacity * sizeof(BranchPoint));
        if (grown == NULL) return false;
        search->branch = grown;
        search->branch_capacity = capacity;
    }
    search->branch[search->n_branch].s = s;
    memcpy(search->branch[search->n_branch].theta, theta, sizeof(double) * NH_N);
    search->n_branch++;
    return true;
}

/* theta at the load s (in s->cc) continued from (start, theta) in `steps` steps (each solved by
 * the chord method, else Newton's), each halved where Newton's method fails down to
 * NH_STABILITY_MIN_STEP of the way
 * (nhfmu.analysis.equilibria._follow_branch); false at a fold, *reached and *beyond its bracket */
static bool continue_branch(Scratch* s, double X, double start, double* theta, int steps, double* reached,
                            double* beyond)
{
    double* load = load_of(&s->cc);
    double target = *load;
    double full = (target - start) / steps, step = full, way = fabs(target - start);
    double trial[NH_N];
    bool factored = false; /* s->newton holds a factored Jacobian of this continuation */
    *reached = start;
    while (*reached != target) {
        bool near = fabs(target - *reached) <= fabs(step) || *reached + step == *reached;
        double value = near ? target : *reached + step;
        *load = value;
        memcpy(trial, theta, sizeof trial);
        bool converged = factored && chord(s, X, trial, false);
        if (!converged) {
            memcpy(trial, theta, sizeof trial);
            converged = factored = chord(s, X, trial, true);
        }
        if (!converged) { /* Newton's method decides */
            memcpy(trial, theta, sizeof trial);
            converged = newton(s, X, trial);
        }
        if (converged) {
            memcpy(theta, trial, sizeof trial);
            *reached = value;
            step = fabs(2.0 * step) >= fabs(full) ? full : 2.0 * step;
            continue;
        }
        step /= 2.0;
        if (fabs(step) < NH_STABILITY_MIN_STEP * way || *reached + step == *reached) {
            *beyond = value;
            *load = target;
            return false;
        }
    }
    return true;
}

/* the equilibrium at X = 0 and load s (beta0 != 0) into s->cc and theta: the violin bow's
 * explicit one, the skate's continued along its branch; false where there is none (*error: out of
 * memory) */
static bool branch_equilibrium(Search* search, double value, double* theta, bool* error)
{
    Scratch* s = search->s;
    s->cc = *search->column;
    *load_of(&s->cc) = value;
    if (s->cc.violin) {
        violin_solution(&s->cc, 0.0, theta);
        return newton(s, 0.0, theta);
    }
    if (search->has_end && value >= search->end_beyond) return false;
    int nearest = -1;
    for (int i = 0; i < search->n_branch; i++)
        if (search->branch[i].s <= value && (nearest < 0 || search->branch[i].s > search->branch[nearest].s))
            nearest = i;
    double start = 0.0, reached, beyond;
    if (nearest >= 0) {
        start = search->branch[nearest].s;
        memcpy(theta, search->branch[nearest].theta, sizeof(double) * NH_N);
    } else {
        memset(theta, 0, sizeof(double) * NH_N); /* the unloaded column */
    }
    bool found = continue_branch(s, 0.0, start, theta, nearest >= 0 ? 4 : NH_STABILITY_STEPS, &reached, &beyond);
    if (!remember(search, found ? value : reached, theta)) *error = true;
    if (!found && (!search->has_end || beyond < search->end_beyond)) {
        search->has_end = true;
        search->end_reached = reached;
        search->end_beyond = beyond;
    }
    return found;
}

/* the spectrum at load s (into s->wr, s->wi) and the reaction there; false with *exists false
 * where there is no equilibrium (beyond the branch's end), or with *error set (no spectrum, the
 * evaluations spent, out of memory) */
static bool spectrum_at(Search* search, double value, bool whole, bool* exists, double* reaction, bool* error)
{
    Scratch* s = search->s;
    double q[NH_NQ] = {0.0};
    *exists = true;
    search->evaluations++;
    if (search->evaluations > NH_CRITICAL_MAX_EVALUATIONS) {
        *error = true;
        return false;
    }
    if (!search->straight && !branch_equilibrium(search, value, q, error)) {
        *exists = false;
        return false;
    }
    /* the low end, or the dense spectrum where it does not converge */
    bool solved = linearize(s, q, search->straight ? value : NAN, reaction) &&
                  (whole ? spectrum(s) : low_spectrum(s) || spectrum(s));
    if (!solved) {
        *error = true;
        return false;
    }
    return true;
}

/* the positions of the `count` eigenvalues of smallest modulus among s->wr, s->wi (count <=
 * s->count) */
static void smallest(const Scratch* s, int count, int* chosen)
{
    bool used[NR] = {false};
    for (int c = 0; c < count; c++) {
        int best = -1;
        for (int i = 0; i < s->count; i++)
            if (!used[i] && (best < 0 || hypot(s->wr[i], s->wi[i]) < hypot(s->wr[best], s->wi[best]))) best = i;
        used[best] = true;
        chosen[c] = best;
    }
}

/* the eigenvalues the search follows: all 2N, or (low) the NH_SEARCH_COUNT of smallest modulus
 * (of the low end's, or of the dense spectrum where that stood in) */
static int followed(const Search* search, int* chosen)
{
    int all = search->s->count, count = search->low && NH_SEARCH_COUNT < all ? NH_SEARCH_COUNT : all;
    if (count == all)
        for (int i = 0; i < all; i++) chosen[i] = i;
    else smallest(search->s, count, chosen);
    return count;
}

/* (largest Re of the complex eigenvalues, largest Re of the real ones) at load s, as
 * nhfmu.analysis.stability.growth_rates; false where there is no equilibrium (*exists false) or
 * on error */
static bool growth_at(Search* search, double value, double* growth, bool* exists, bool* error)
{
    Scratch* s = search->s;
    double reaction;
    if (!spectrum_at(search, value, !search->low, exists, &reaction, error)) return false;
    int chosen[NR], count = followed(search, chosen);
    double scale = 1.0;
    for (int c = 0; c < count; c++) scale = fmax(scale, hypot(s->wr[chosen[c]], s->wi[chosen[c]]));
    growth[0] = growth[1] = -scale;
    for (int c = 0; c < count; c++) {
        int i = chosen[c];
        bool real = fabs(s->wi[i]) <= 1e-7 * fmax(hypot(s->wr[i], s->wi[i]), 1.0);
        growth[real] = fmax(growth[real], s->wr[i]);
    }
    return true;
}

/* beyond the branch's end counts as unstable (the library's EquilibriumError) */
static bool unstable_at(Search* search, double value, bool* unstable)
{
    double g[2];
    bool exists, error = false;
    if (growth_at(search, value, g, &exists, &error)) *unstable = fmax(g[0], g[1]) > search->tol;
    else *unstable = true;
    return !error;
}

/* growth[which] - offset at s (Brent's function); false where there is none (*error on error) */
static bool crossing_function(Search* search, int which, double offset, double value, double* f, bool* error)
{
    double g[2];
    bool exists;
    if (!growth_at(search, value, g, &exists, error)) return false;
    *f = g[which] - offset;
    return true;
}

/* The root of growth[which] - offset in [a, b] by Brent's method as scipy.optimize.brentq
 * (scipy/optimize/Zeros/brentq.c) takes it, with the library's xtol and rtol: the same steps on
 * the same function, hence the same root where the bracket holds several; false where a point
 * has no equilibrium or on error */
static bool brent(Search* search, int which, double offset, double a, double b, double xtol, double rtol,
                  double* root, bool* error)
{
    double xpre = a, xcur = b, xblk = 0.0, fpre, fcur, fblk = 0.0, spre = 0.0, scur = 0.0;
    if (!crossing_function(search, which, offset, xpre, &fpre, error) ||
        !crossing_function(search, which, offset, xcur, &fcur, error))
        return false;
    *root = xpre;
    if (fpre == 0.0) return true;
    *root = xcur;
    if (fcur == 0.0) return true;
    for (int iteration = 0; iteration < 200; iteration++) {
        if (fpre != 0.0 && fcur != 0.0 && (signbit(fpre) != signbit(fcur))) {
            xblk = xpre;
            fblk = fpre;
            spre = scur = xcur - xpre;
        }
        if (fabs(fblk) < fabs(fcur)) {
            xpre = xcur;
            xcur = xblk;
            xblk = xpre;
            fpre = fcur;
            fcur = fblk;
            fblk = fpre;
        }
        double delta = (xtol + rtol * fabs(xcur)) / 2.0, sbis = (xblk - xcur) / 2.0;
        if (fcur == 0.0 || fabs(sbis) < delta) break;
        if (fabs(spre) > delta && fabs(fcur) < fabs(fpre)) {
            double stry;
            if (xpre == xblk) { /* interpolate */
                stry = -fcur * (xcur - xpre) / (fcur - fpre);
            } else { /* extrapolate */
                double dpre = (fpre - fcur) / (xpre - xcur), dblk = (fblk - fcur) / (xblk - xcur);
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre));
            }
            if (2.0 * fabs(stry) < fmin(fabs(spre), 3.0 * fabs(sbis) - delta)) { /* a good short step */
                spre = scur;
                scur = stry;
            } else {
                spre = sbis;
                scur = sbis;
            }
        } else {
            spre = sbis;
            scur = sbis;
        }
        xpre = xcur;
        fpre = fcur;
        xcur += fabs(scur) > delta ? scur : (sbis > 0.0 ? delta : -delta);
        if (!crossing_function(search, which, offset, xcur, &fcur, error)) return false;
    }
    *root = xcur;
    return true;
}

/* the smallest s of the grid lo + (hi - lo) k / scan where growth[which] exceeds the noise
 * level, refined by Brent's method as the library refines it (xtol 1e-13 max(1, |s|), rtol
 * 1e-13): with damping the growth rate passes through 0, without it jumps from 0 to > 0 (then the
 * root of growth - tol); none where a grid point has no equilibrium. *found false where none;
 * false on error */
static bool first_crossing(Search* search, int which, double lo, double hi, int scan, bool* found, double* s_cr)
{
    double g[2], prev = lo;
    bool exists, error = false;
    *found = false;
    for (int k = 1; k <= scan; k++) {
        double value = lo + (hi - lo) * k / scan;
        if (!growth_at(search, value, g, &exists, &error)) return !error;
        if (g[which] > search->tol) {
            double g_prev[2];
            if (!growth_at(search, prev, g_prev, &exists, &error)) return !error;
            double offset = search->damped && g_prev[which] < 0.0 ? 0.0 : search->tol;
            if (!brent(search, which, offset, prev, value, 1e-13 * fmax(1.0, fabs(value)), 1e-13, s_cr, &error))
                return !error; /* no equilibrium within the bracket: none found */
            *found = true;
            return true;
        }
        prev = value;
    }
    return true;
}

static double median_modulus(Scratch* s, const int* chosen, int count)
{
    for (int c = 0; c < count; c++) s->moduli[c] = hypot(s->wr[chosen[c]], s->wi[chosen[c]]);
    qsort(s->moduli, (size_t)count, sizeof(double), by_value);
    return count % 2 ? s->moduli[count / 2] : 0.5 * (s->moduli[count / 2 - 1] + s->moduli[count / 2]);
}

/* one search (nhfmu.analysis.stability._search): the first flutter and divergence load values
 * (found[], loads[]) and the load value up to which they were searched; false on error */
static bool search_loads(Search* search, bool* found, double* loads, double* searched)
{
    Scratch* s = search->s;
    double g[2];
    bool exists, error = false;
    found[0] = found[1] = false;
    if (!growth_at(search, 0.0, g, &exists, &error)) return false;
    int chosen[NR], count = followed(search, chosen);
    search->tol = NH_STABILITY_NOISE * fmax(1.0, median_modulus(s, chosen, count));
    search->damped = false;
    for (int i = 0; i < NH_NQ * NH_NQ; i++) search->damped = search->damped || s->C[i] != 0.0;
    /* the bracket of the first instability from the Euler-like scale min(k_i / l_i) / N (over K
     * where the load is Delta) */
    double scale = INFINITY;
    for (int i = 0; i < NH_N; i++) scale = fmin(scale, search->column->k[i] / search->column->l[i]);
    scale /= NH_N;
    if (!search->straight && search->column->spring) scale /= search->column->K;
    double hi = scale;
    bool unstable = false, ok = unstable_at(search, hi, &unstable);
    if (ok && unstable) {
        bool below = true;
        while (ok && hi > scale * ldexp(1.0, -NH_CRITICAL_DOUBLINGS) && (ok = unstable_at(search, hi / 2, &below)) &&
               below)
            hi /= 2;
    } else {
        while (ok && hi < scale * ldexp(1.0, NH_CRITICAL_DOUBLINGS) && !unstable) {
            hi *= 2;
            ok = unstable_at(search, hi, &unstable);
        }
    }
    int scan = NH_N <= 10 ? 24 : 2;
    *searched = 0.0;
    for (int interval = -1; ok && interval < NH_CRITICAL_EXTEND; interval++) {
        double lo = interval < 0 ? (scan <= 2 ? hi / 2 : 0.0) : hi * ldexp(1.0, interval);
        double top = interval < 0 ? hi : hi * ldexp(1.0, interval + 1);
        for (int which = 0; which < 2 && ok; which++)
            if (!found[which]) ok = first_crossing(search, which, lo, top, scan, &found[which], &loads[which]);
        *searched = top;
        if (found[0] && found[1]) break;
        if (search->has_end && search->end_beyond <= top) break; /* no load beyond the branch's end */
    }
    if (search->has_end) *searched = fmin(*searched, search->end_reached);
    return ok;
}

/* whether at the flutter load found on the low spectrum no other eigenvalue of the whole one
 * grows beyond the noise level (nhfmu.analysis.stability._only_pair_unstable); false on error */
static bool only_pair_unstable(Search* search, double flutter, bool* only)
{
    Scratch* s = search->s;
    double reaction;
    bool exists, error = false;
    *only = true;
    if (!spectrum_at(search, flutter, true, &exists, &reaction, &error)) return !error;
    int chosen[NR], all[NR];
    smallest(s, NH_SEARCH_COUNT < NR ? NH_SEARCH_COUNT : NR, chosen);
    for (int i = 0; i < NR; i++) all[i] = i;
    double noise = NH_STABILITY_NOISE * fmax(1.0, median_modulus(s, all, NR));
    for (int i = 0; i < NR; i++) {
        bool low = false;
        for (int c = 0; c < NH_SEARCH_COUNT && c < NR; c++) low = low || chosen[c] == i;
        if (!low && s->wr[i] > noise) *only = false;
    }
    return true;
}

static void forget_branch(Search* search)
{
    search->n_branch = 0;
    search->has_end = false;
}

int nh_column_critical_loads(const NhColumn* column, NhCriticalLoads* result)
{
    memset(result, 0, sizeof *result);
    Search search;
    memset(&search, 0, sizeof search);
    search.s = (Scratch*)calloc(1, sizeof(Scratch));
    if (search.s == NULL) return NH_FAILED;
    search.column = nh_column_constants(column);
    search.s->cc = *search.column;
    search.straight = search.column->sin_b == 0.0;
    search.low = NH_N >= NH_LOW_SEARCH_N;
    bool found[2] = {false, false};
    double loads[2] = {0.0, 0.0}, searched = 0.0;
    bool ok = search_loads(&search, found, loads, &searched);
    if (ok && search.low && found[0]) {
        bool only = true;
        ok = only_pair_unstable(&search, loads[0], &only);
        if (ok && !only) { /* another eigenvalue grows there: the search again on all of them */
            search.low = false;
            forget_branch(&search);
            ok = search_loads(&search, found, loads, &searched);
        }
    }
    /* the critical reactions p at the load values found */
    for (int which = 0; which < 2 && ok; which++) {
        if (!found[which] || search.straight) continue;
        double reaction;
        bool exists, error = false;
        ok = spectrum_at(&search, loads[which], !search.low, &exists, &reaction, &error);
        loads[which] = reaction;
    }
    result->evaluations = search.evaluations;
    free(search.branch);
    free(search.s);
    if (!ok) return NH_OK; /* no spectrum somewhere, or the evaluations spent: not available */
    result->computed = true;
    result->has_flutter = found[0];
    result->flutter = loads[0];
    result->has_divergence = found[1];
    result->divergence = loads[1];
    /* as the block load P: the reaction on the straight column, F, or K Delta */
    result->searched_to = !search.straight && search.column->spring ? search.column->K * searched : searched;
    return NH_OK;
}

int nh_column_low_spectrum(const NhColumn* column, double value, double* wr, double* wi)
{
    Search search;
    memset(&search, 0, sizeof search);
    search.s = (Scratch*)calloc(1, sizeof(Scratch));
    if (search.s == NULL) return 0;
    search.column = nh_column_constants(column);
    search.s->cc = *search.column;
    search.straight = search.column->sin_b == 0.0;
    double q[NH_NQ] = {0.0}, reaction;
    bool error = false;
    int count = 0;
    if ((search.straight || branch_equilibrium(&search, value, q, &error)) &&
        linearize(search.s, q, search.straight ? value : NAN, &reaction) && low_spectrum(search.s)) {
        count = search.s->count;
        memcpy(wr, search.s->wr, sizeof(double) * (size_t)count);
        memcpy(wi, search.s->wi, sizeof(double) * (size_t)count);
    }
    free(search.branch);
    free(search.s);
    return count;
}

double nh_nearer_critical_load(const NhCriticalLoads* critical)
{
    double nearer = 0.0;
    if (critical->has_flutter) nearer = critical->flutter;
    if (critical->has_divergence && (nearer == 0.0 || critical->divergence < nearer)) nearer = critical->divergence;
    return nearer;
}

double nh_load_margin(const NhStability* stability, const NhCriticalLoads* critical)
{
    double nearer = nh_nearer_critical_load(critical);
    return nearer > 0.0 && stability->has_equilibrium ? stability->reaction / nearer : 0.0;
}

int nh_column_stability_outputs(const NhColumn* column, double X, NhCriticalLoads* critical, bool critical_known,
                                double* values)
{
    NhStability s;
    if (!critical_known && nh_column_critical_loads(column, critical) != NH_OK) return NH_FAILED;
    if (nh_column_stability(column, X, &s) != NH_OK) return NH_FAILED;
    const NhCriticalLoads c = *critical;
    double out[NH_STABILITY_VALUES] = {
        s.has_equilibrium ? s.growth_rate : 0.0,
        s.has_equilibrium ? s.growth_frequency : 0.0,
        s.has_equilibrium && s.stable,
        s.has_equilibrium && s.trusted,
        c.computed,
        c.has_flutter ? c.flutter : 0.0,
        c.has_flutter,
        c.has_divergence ? c.divergence : 0.0,
        c.has_divergence,
        c.searched_to,
        nh_load_margin(&s, &c),
    };
    memcpy(values, out, sizeof out);
    return NH_OK;
}
