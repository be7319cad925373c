#include "column_stability.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "eigen.h"

#define NR (2 * NH_N) /* the reduced states [theta, omega] */

typedef struct {
    ColumnConstants cc; /* the column's, its load parameter moved along the branch */
    DualWorkspace dual;
    RealWorkspace real;
    double jacobian[NH_NZ * NH_NZ]; /* d dz / d z, column by column (row i, column j at i * NH_NZ + j) */
    double reduced[NR * NR], balanced[NR * NR], wr[NR], wi[NR], moduli[NR];
    double newton[NH_N * NH_N], step[NH_N];
    char message[NH_MESSAGE_SIZE];
} Scratch;

bool nh_stability_depends_on_X(const NhColumn* column)
{
    const ColumnConstants* cc = nh_column_constants(column);
    return cc->spring || (cc->violin && cc->sin_b != 0.0);
}

/* the Jacobian's columns `first` .. `first + count - 1` at z (no inputs), or false */
static bool jacobian_columns(Scratch* s, const double* z, int first, int count)
{
    Dual zd[NH_NZ], dz[NH_NZ];
    Text why;
    text_init(&why, s->message, sizeof s->message);
    for (int j = first; j < first + count; j++) {
        for (int i = 0; i < NH_NZ; i++) zd[i] = (Dual){z[i], i == j ? 1.0 : 0.0};
        if (column_evaluate_dual(&s->cc, zd, NULL, dz, NULL, &s->dual, &why) != EVAL_OK) return false;
        for (int i = 0; i < NH_NZ; i++) {
            if (!isfinite(dz[i].d)) return false;
            s->jacobian[i * NH_NZ + j] = dz[i].d;
        }
    }
    return true;
}

/* x <- m^-1 x by Gaussian elimination with partial pivoting (m, n x n, overwritten); false where
 * m is singular */
static bool solve(int n, double* m, double* x)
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
            double swap = x[k];
            x[k] = x[best];
            x[best] = swap;
        }
        for (int i = k + 1; i < n; i++) {
            double f = m[i * n + k] / m[k * n + k];
            for (int j = k + 1; j < n; j++) m[i * n + j] -= f * m[k * n + j];
            x[i] -= f * x[k];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        for (int j = i + 1; j < n; j++) x[i] -= m[i * n + j] * x[j];
        x[i] /= m[i * n + i];
    }
    return true;
}

/* Newton's method on the accelerations at rest, omega dot (theta, X, 0) = 0: at rest the
 * accelerations vanish exactly where - grad V = p a, the equilibrium's equations; from theta,
 * at the load in s->cc; false where it does not converge */
static bool newton(Scratch* s, double X, double* theta)
{
    double z[NH_NZ] = {0.0};
    for (int iteration = 0; iteration < NH_STABILITY_NEWTON; iteration++) {
        memcpy(z, theta, sizeof(double) * NH_N);
        z[NH_N] = X;
        if (!jacobian_columns(s, z, 0, NH_N)) return false;
        double size = 1.0, change = 0.0;
        for (int i = 0; i < NH_N; i++)
            for (int j = 0; j < NH_N; j++) s->newton[i * NH_N + j] = s->jacobian[(NH_NQ + i) * NH_NZ + j];
        double dz[NH_NZ];
        Text why;
        text_init(&why, s->message, sizeof s->message);
        if (column_evaluate_real(&s->cc, z, NULL, dz, NULL, &s->real, &why) != EVAL_OK) return false;
        for (int i = 0; i < NH_N; i++) s->step[i] = -dz[NH_NQ + i];
        if (!solve(NH_N, s->newton, s->step)) return false;
        for (int i = 0; i < NH_N; i++) {
            if (!isfinite(s->step[i])) return false;
            theta[i] += s->step[i];
            size = fmax(size, fabs(theta[i]));
            change = fmax(change, fabs(s->step[i]));
        }
        if (change > 1.0) return false; /* a jump to another branch: the step was too long */
        if (change <= 1e-14 * size) return true;
    }
    return false;
}

static double *load_of(ColumnConstants* cc)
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
    double z[NH_NZ] = {0.0};
    z[NH_N] = X;
    bool found = s->cc.sin_b == 0.0 || follow_branch(s, X, z); /* beta0 = 0: the straight column */
    s->cc = *nh_column_constants(column);
    if (found && s->cc.sin_b != 0.0) found = newton(s, X, z); /* polished at the load itself */
    double dz[NH_NZ], out[NH_OUTPUTS];
    Text why;
    text_init(&why, s->message, sizeof s->message);
    found = found && column_evaluate_real(&s->cc, z, NULL, dz, out, &s->real, &why) == EVAL_OK;
    found = found && jacobian_columns(s, z, 0, NH_N + 1 + NH_N);
    if (!found) {
        free(s);
        return NH_OK;
    }
    memcpy(result->theta, z, sizeof result->theta);
    result->reaction = out[OUT_p];
    /* on w . q = 0: dX = -(w_theta / w_X) . dtheta, and -w_theta / w_X is d Xdot / d omega */
    const double* J = s->jacobian;
    for (int i = 0; i < NR; i++) {
        int row = i < NH_N ? i : NH_NQ + (i - NH_N);
        for (int j = 0; j < NH_N; j++) {
            s->reduced[i * NR + j] = J[row * NH_NZ + j] + J[row * NH_NZ + NH_N] * J[NH_N * NH_NZ + NH_NQ + j];
            s->reduced[i * NR + NH_N + j] = J[row * NH_NZ + NH_NQ + j];
        }
    }
    nh_balance(NR, s->reduced);
    memcpy(s->balanced, s->reduced, sizeof s->balanced);
    if (!nh_eigenvalues(NR, s->reduced, s->wr, s->wi)) {
        free(s);
        return NH_OK;
    }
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
    result->stable = !(s->wr[right] > NH_STABILITY_NOISE * fmax(1.0, median));
    result->condition = nh_eigenvalue_condition(NR, s->balanced, s->wr[right], s->wi[right]);
    result->trusted = result->condition * DBL_EPSILON <= NH_STABILITY_TRUST_RTOL;
    free(s);
    return NH_OK;
}
