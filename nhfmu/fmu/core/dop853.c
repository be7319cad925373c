#include "dop853.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "dop853_coefficients.h"

bool dop853_create(Dop853* st, size_t n, double rtol, double atol)
{
    memset(st, 0, sizeof *st);
    size_t rows = 3 + DOP853_INTERPOLATOR_POWER + DOP853_STAGES_EXTENDED + 1;
    st->block = (double*)calloc(rows * n, sizeof(double));
    if (st->block == NULL) return false;
    st->n = n;
    st->rtol = rtol;
    st->atol = atol;
    st->z = st->block;
    st->f = st->z + n;
    st->z_old = st->f + n;
    st->F = st->z_old + n;
    st->K = st->F + DOP853_INTERPOLATOR_POWER * n;
    st->y = st->K + DOP853_STAGES_EXTENDED * n;
    return true;
}

void dop853_destroy(Dop853* st)
{
    free(st->block);
    st->block = NULL;
}

static double rms(const double* v, const double* scale, size_t n)
{
    double sum = 0.0;
    for (size_t i = 0; i < n; i++) sum += (v[i] / scale[i]) * (v[i] / scale[i]);
    return sqrt(sum / (double)n);
}

/* np.maximum: nan if either is nan (fmax would drop it) */
static double maximum(double a, double b)
{
    return (isnan(a) || isnan(b)) ? NAN : fmax(a, b);
}

static bool all_finite(const double* v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return false;
    return true;
}

static bool too_large(const Dop853* st, const char* what, double h, Text* message)
{
    text_printf(message, "initial step size ");
    text_repr(message, h);
    text_printf(message, " at t = ");
    text_g(message, st->t, 9);
    text_printf(message, " s: the state ");
    text_list(message, st->z, st->n);
    text_printf(message, " is too large%s", what);
    return false;
}

/* scipy's select_initial_step (Hairer, Norsett & Wanner II.4) */
static bool initial_step(Dop853* st, Dop853Rhs rhs, void* context, Text* message)
{
    size_t n = st->n;
    double* scale = st->K; /* scratch rows */
    double* f1 = st->K + n;
    double* diff = st->K + 2 * n;
    for (size_t i = 0; i < n; i++) scale[i] = st->atol + fabs(st->z[i]) * st->rtol;
    double d0 = rms(st->z, scale, n), d1 = rms(st->f, scale, n);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    if (!(0.0 < h0 && h0 < INFINITY)) return too_large(st, " (its norms overflow)", h0, message);
    for (size_t i = 0; i < n; i++) st->y[i] = st->z[i] + h0 * st->f[i];
    if (rhs(context, st->y, f1, message) != EVAL_OK) return false;
    for (size_t i = 0; i < n; i++) diff[i] = f1[i] - st->f[i];
    double d2 = rms(diff, scale, n) / h0;
    double h1;
    if (d1 <= 1e-15 && d2 <= 1e-15) {
        h1 = fmax(1e-6, h0 * 1e-3);
    } else {
        double largest = d2 > d1 ? d2 : d1; /* Python's max(d1, d2): d1 when d2 is nan */
        h1 = pow(0.01 / largest, 1.0 / 8.0);
    }
    double h = h1 < 100.0 * h0 ? h1 : 100.0 * h0;
    if (!(0.0 < h && h < INFINITY)) return too_large(st, "", h, message);
    st->h_abs = h;
    return true;
}

bool dop853_start(Dop853* st, Dop853Rhs rhs, void* context, bool initial, Text* message)
{
    st->has_dense = false;
    if (rhs(context, st->z, st->f, message) != EVAL_OK) return false;
    if (!all_finite(st->f, st->n)) {
        text_printf(message, "non-finite derivative at the start (t = ");
        text_g(message, st->t, 9);
        text_printf(message, " s): the state ");
        text_list(message, st->z, st->n);
        text_printf(message, " is too large");
        return false;
    }
    st->err_old = DOP853_ERR_OLD_FLOOR;
    if (initial || st->h_abs == 0.0) return initial_step(st, rhs, context, message);
    return true;
}

/* K[s] = rhs(z + h * sum_j a[j] K[j], j < s) */
static EvalStatus stage(Dop853* st, Dop853Rhs rhs, void* context, const double* a, size_t s, double h,
                       Text* why)
{
    size_t n = st->n;
    for (size_t i = 0; i < n; i++) {
        double sum = 0.0;
        for (size_t j = 0; j < s; j++) sum += a[j] * st->K[j * n + i];
        st->y[i] = st->z[i] + sum * h;
    }
    return rhs(context, st->y, st->K + s * n, why);
}

static bool failed_at(const Dop853* st, const char* why, Text* message)
{
    text_printf(message, "at t = ");
    text_g(message, st->t, 9);
    text_printf(message, " s: %s", why);
    return false;
}

/* 10 units in the last place of x >= 0 (inf for the largest double) */
static double ten_ulp(double x)
{
    return 10.0 * (nextafter(x, INFINITY) - x);
}

bool dop853_step(Dop853* st, Dop853Rhs rhs, void* context, double t_end, Text* message)
{
    size_t n = st->n;
    double t = st->t;
    /* relative to the larger of |t| and |t_end|: 10 ulp of t alone vanish at t = 0 (5e-323) */
    double min_step = ten_ulp(fmax(fabs(t), fabs(t_end)));
    double h_abs = st->h_abs, h = 0.0;
    bool rejected = false;
    char why_buffer[NH_MESSAGE_SIZE];
    Text why;
    double* z_new = st->F; /* the dense rows are rebuilt below, after z_new is used */
    double* f_new = st->K + DOP853_STAGES * n;
    for (;;) {
        if (h_abs < min_step) {
            text_printf(message, "step size ");
            text_g(message, h_abs, 3);
            text_printf(message, " s underflow at t = ");
            text_g(message, t, 9);
            text_printf(message, " s");
            return false;
        }
        h = h_abs;
        memcpy(st->K, st->f, n * sizeof(double));
        text_init(&why, why_buffer, sizeof why_buffer);
        EvalStatus status = EVAL_OK;
        for (size_t s = 1; s < DOP853_STAGES && status == EVAL_OK; s++)
            status = stage(st, rhs, context, DOP853_A[s], s, h, &why);
        if (status == EVAL_OK) {
            for (size_t i = 0; i < n; i++) {
                double sum = 0.0;
                for (size_t j = 0; j < DOP853_STAGES; j++) sum += DOP853_B[j] * st->K[j * n + i];
                z_new[i] = st->z[i] + h * sum;
            }
            status = rhs(context, z_new, f_new, &why);
        }
        if (status == EVAL_FAILED) return failed_at(st, why_buffer, message);
        double err = INFINITY; /* an overflowed stage rejects the step */
        if (status == EVAL_OK) {
            double e5 = 0.0, e3 = 0.0;
            for (size_t i = 0; i < n; i++) {
                double scale = st->atol + maximum(fabs(st->z[i]), fabs(z_new[i])) * st->rtol;
                double s5 = 0.0, s3 = 0.0;
                for (size_t j = 0; j <= DOP853_STAGES; j++) {
                    s5 += DOP853_E5[j] * st->K[j * n + i];
                    s3 += DOP853_E3[j] * st->K[j * n + i];
                }
                e5 += (s5 / scale) * (s5 / scale);
                e3 += (s3 / scale) * (s3 / scale);
            }
            err = (e5 == 0.0 && e3 == 0.0) ? 0.0 : h * e5 / sqrt((e5 + 0.01 * e3) * (double)n);
            if (!isfinite(err)) err = INFINITY;
        }
        if (err < 1.0) {
            /* PI control after an accepted step, the plain control after a rejected one */
            double factor = err == 0.0 ? DOP853_MAX_FACTOR
                                       : fmin(DOP853_MAX_FACTOR, DOP853_SAFETY * pow(err, -DOP853_PI_ALPHA) *
                                                                     pow(st->err_old, DOP853_PI_BETA));
            if (rejected) factor = fmin(1.0, factor);
            st->h_abs = h_abs * factor;
            st->err_old = fmax(err, DOP853_ERR_OLD_FLOOR);
            break;
        }
        h_abs *= fmax(DOP853_MIN_FACTOR, DOP853_SAFETY * pow(err, DOP853_ERR_EXPONENT));
        rejected = true;
        st->n_rejected++;
    }
    if (!all_finite(z_new, n)) {
        text_printf(message, "non-finite state at t = ");
        text_g(message, t + h, 9);
        text_printf(message, " s");
        return false;
    }
    /* the dense output on [t, t + h] only for the step that reaches t_end, the one a communication
     * point lies in (the others would spend 3 of their 15 evaluations on it for nothing) */
    bool dense = t + h >= t_end;
    if (dense)
        for (size_t s = DOP853_STAGES + 1; s < DOP853_STAGES_EXTENDED; s++)
            if (stage(st, rhs, context, DOP853_A[s], s, h, &why) != EVAL_OK)
                return failed_at(st, why_buffer, message);
    /* F: [dz, h f - dz, 2 dz - h (f_new + f), h D K]; z_new lives in F[0] until here */
    double* F = st->F;
    for (size_t i = 0; i < n; i++) {
        double next = z_new[i], dz = next - st->z[i];
        if (dense) {
            F[i] = dz;
            F[n + i] = h * st->f[i] - dz;
            F[2 * n + i] = 2.0 * dz - h * (f_new[i] + st->f[i]);
            for (size_t r = 0; r < DOP853_INTERPOLATOR_POWER - 3; r++) {
                double sum = 0.0;
                for (size_t j = 0; j < DOP853_STAGES_EXTENDED; j++) sum += DOP853_D[r][j] * st->K[j * n + i];
                F[(3 + r) * n + i] = h * sum;
            }
        }
        st->z_old[i] = st->z[i];
        st->z[i] = next;
        st->f[i] = f_new[i];
    }
    st->t_old = t;
    st->t = t + h;
    st->has_dense = dense;
    st->n_steps++;
    return true;
}

void dop853_dense(const Dop853* st, double t, double* out)
{
    size_t n = st->n;
    if (t == st->t || !st->has_dense) {
        memcpy(out, st->z, n * sizeof(double));
        return;
    }
    /* z_old + x (F0 + (1-x) (F1 + x (F2 + (1-x) (F3 + ...)))) as weights of the rows F_i, summed
     * row by row (contiguous) before z_old is added, as Simulation._dense sums them */
    double x = (t - st->t_old) / (st->t - st->t_old), c = 1.0;
    for (size_t i = 0; i < n; i++) out[i] = 0.0;
    for (size_t r = 0; r < DOP853_INTERPOLATOR_POWER; r++) {
        c *= (r % 2 == 0) ? x : 1.0 - x;
        const double* row = st->F + r * n;
        for (size_t i = 0; i < n; i++) out[i] += c * row[i];
    }
    for (size_t i = 0; i < n; i++) out[i] += st->z_old[i];
}

/* the saved scalars, then z, f, z_old, F: fixed-width fields without implicit padding (72 bytes
 * on every platform, little-endian on all the FMUs are built for), so that a state saved on one
 * platform restores on another (unsigned long is 4 bytes on Windows, 8 elsewhere) */
typedef struct {
    double rtol, atol, t, h_abs, err_old, t_old;
    uint64_t n_steps, n_rejected;
    int32_t has_dense, reserved;
} Dop853Scalars;
typedef char dop853_scalars_are_72_bytes[sizeof(Dop853Scalars) == 72 ? 1 : -1];
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the FMU states are little-endian"
#endif

size_t dop853_state_size(size_t n)
{
    return sizeof(Dop853Scalars) + (3 + DOP853_INTERPOLATOR_POWER) * n * sizeof(double);
}

void dop853_save(const Dop853* st, unsigned char* bytes)
{
    Dop853Scalars s = {st->rtol,    st->atol,    st->t, st->h_abs, st->err_old, st->t_old,
                       st->n_steps, st->n_rejected, st->has_dense, 0};
    memcpy(bytes, &s, sizeof s);
    memcpy(bytes + sizeof s, st->block, (3 + DOP853_INTERPOLATOR_POWER) * st->n * sizeof(double));
}

void dop853_load(Dop853* st, const unsigned char* bytes)
{
    Dop853Scalars s;
    memcpy(&s, bytes, sizeof s);
    st->rtol = s.rtol;
    st->atol = s.atol;
    st->t = s.t;
    st->h_abs = s.h_abs;
    st->err_old = s.err_old;
    st->t_old = s.t_old;
    st->n_steps = (unsigned long)s.n_steps;
    st->n_rejected = (unsigned long)s.n_rejected;
    st->has_dense = s.has_dense != 0;
    memcpy(st->block, bytes + sizeof s, (3 + DOP853_INTERPOLATOR_POWER) * st->n * sizeof(double));
}
