#include "eigen.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>

#define A(i, j) a[(size_t)(i) * (size_t)n + (size_t)(j)]

void nh_balance(int n, double* a)
{
    const double radix = 2.0, sqrdx = 4.0;
    bool done = false;
    while (!done) {
        done = true;
        for (int i = 0; i < n; i++) {
            double r = 0.0, c = 0.0;
            for (int j = 0; j < n; j++) {
                if (j == i) continue;
                c += fabs(A(j, i));
                r += fabs(A(i, j));
            }
            if (c == 0.0 || r == 0.0) continue;
            double g = r / radix, f = 1.0, s = c + r;
            while (c < g) {
                f *= radix;
                c *= sqrdx;
            }
            g = r * radix;
            while (c > g) {
                f /= radix;
                c /= sqrdx;
            }
            if ((c + r) / f < 0.95 * s) {
                done = false;
                g = 1.0 / f;
                for (int j = 0; j < n; j++) A(i, j) *= g;
                for (int j = 0; j < n; j++) A(j, i) *= f;
            }
        }
    }
}

/* Householder reflections from the left and the right: a similarity to upper Hessenberg form */
static void hessenberg(int n, double* a, double* v)
{
    for (int k = 0; k + 2 < n; k++) {
        double scale = 0.0;
        for (int i = k + 1; i < n; i++) scale += fabs(A(i, k));
        if (scale == 0.0) continue;
        double norm2 = 0.0;
        for (int i = k + 1; i < n; i++) {
            v[i] = A(i, k) / scale;
            norm2 += v[i] * v[i];
        }
        double alpha = v[k + 1] >= 0.0 ? -sqrt(norm2) : sqrt(norm2);
        v[k + 1] -= alpha; /* v = x - alpha e1, no cancellation */
        double beta = 0.0; /* v . v / 2 */
        for (int i = k + 1; i < n; i++) beta += v[i] * v[i];
        beta *= 0.5;
        if (beta == 0.0) continue;
        for (int j = k; j < n; j++) { /* (I - v v^T / beta) a */
            double s = 0.0;
            for (int i = k + 1; i < n; i++) s += v[i] * A(i, j);
            s /= beta;
            for (int i = k + 1; i < n; i++) A(i, j) -= s * v[i];
        }
        for (int i = 0; i < n; i++) { /* a (I - v v^T / beta) */
            double s = 0.0;
            for (int j = k + 1; j < n; j++) s += A(i, j) * v[j];
            s /= beta;
            for (int j = k + 1; j < n; j++) A(i, j) -= s * v[j];
        }
        A(k + 1, k) = alpha * scale;
        for (int i = k + 2; i < n; i++) A(i, k) = 0.0;
    }
}

static double signed_as(double magnitude, double sign)
{
    return sign >= 0.0 ? fabs(magnitude) : -fabs(magnitude);
}

/* the Francis double-shift QR iteration on the Hessenberg matrix a (its active block l..nn) */
static bool hessenberg_qr(int n, double* a, double* wr, double* wi)
{
    double norm = 0.0, t = 0.0, p = 0.0, q = 0.0, r = 0.0, s, w, x, y, z;
    for (int i = 0; i < n; i++)
        for (int j = i > 0 ? i - 1 : 0; j < n; j++) norm += fabs(A(i, j));
    int nn = n - 1;
    while (nn >= 0) {
        int its = 0, l;
        do {
            for (l = nn; l >= 1; l--) { /* a negligible subdiagonal element splits the matrix */
                s = fabs(A(l - 1, l - 1)) + fabs(A(l, l));
                if (s == 0.0) s = norm;
                if (fabs(A(l, l - 1)) + s == s) {
                    A(l, l - 1) = 0.0;
                    break;
                }
            }
            x = A(nn, nn);
            if (l == nn) { /* one root found */
                wr[nn] = x + t;
                wi[nn] = 0.0;
                nn--;
                continue;
            }
            y = A(nn - 1, nn - 1);
            w = A(nn, nn - 1) * A(nn - 1, nn);
            if (l == nn - 1) { /* two roots: of the trailing 2 x 2 block */
                p = 0.5 * (y - x);
                q = p * p + w;
                z = sqrt(fabs(q));
                x += t;
                if (q >= 0.0) {
                    z = p + signed_as(z, p);
                    wr[nn - 1] = wr[nn] = x + z;
                    if (z != 0.0) wr[nn] = x - w / z;
                    wi[nn - 1] = wi[nn] = 0.0;
                } else {
                    wr[nn - 1] = wr[nn] = x + p;
                    wi[nn - 1] = z;
                    wi[nn] = -z;
                }
                nn -= 2;
                continue;
            }
            if (its == NH_EIGEN_MAX_SWEEPS) return false;
            if (its > 0 && its % 10 == 0) { /* an exceptional shift breaks a cycle */
                t += x;
                for (int i = 0; i <= nn; i++) A(i, i) -= x;
                s = fabs(A(nn, nn - 1)) + fabs(A(nn - 1, nn - 2));
                y = x = 0.75 * s;
                w = -0.4375 * s * s;
            }
            its++;
            int m;
            for (m = nn - 2; m >= l; m--) { /* two small consecutive subdiagonal elements */
                z = A(m, m);
                r = x - z;
                s = y - z;
                p = (r * s - w) / A(m + 1, m) + A(m, m + 1);
                q = A(m + 1, m + 1) - z - r - s;
                r = A(m + 2, m + 1);
                s = fabs(p) + fabs(q) + fabs(r);
                p /= s;
                q /= s;
                r /= s;
                if (m == l) break;
                double u = fabs(A(m, m - 1)) * (fabs(q) + fabs(r));
                double v = fabs(p) * (fabs(A(m - 1, m - 1)) + fabs(z) + fabs(A(m + 1, m + 1)));
                if (u + v == v) break;
            }
            for (int i = m + 2; i <= nn; i++) {
                A(i, i - 2) = 0.0;
                if (i != m + 2) A(i, i - 3) = 0.0;
            }
            for (int k = m; k <= nn - 1; k++) { /* the double-shift sweep, a bulge chased down */
                if (k != m) {
                    p = A(k, k - 1);
                    q = A(k + 1, k - 1);
                    r = k != nn - 1 ? A(k + 2, k - 1) : 0.0;
                    x = fabs(p) + fabs(q) + fabs(r);
                    if (x != 0.0) {
                        p /= x;
                        q /= x;
                        r /= x;
                    }
                }
                s = signed_as(sqrt(p * p + q * q + r * r), p);
                if (s == 0.0) continue;
                if (k == m) {
                    if (l != m) A(k, k - 1) = -A(k, k - 1);
                } else {
                    A(k, k - 1) = -s * x;
                }
                p += s;
                x = p / s;
                y = q / s;
                z = r / s;
                q /= p;
                r /= p;
                for (int j = k; j <= nn; j++) {
                    p = A(k, j) + q * A(k + 1, j);
                    if (k != nn - 1) {
                        p += r * A(k + 2, j);
                        A(k + 2, j) -= p * z;
                    }
                    A(k + 1, j) -= p * y;
                    A(k, j) -= p * x;
                }
                int last = nn < k + 3 ? nn : k + 3;
                for (int i = l; i <= last; i++) {
                    p = x * A(i, k) + y * A(i, k + 1);
                    if (k != nn - 1) {
                        p += z * A(i, k + 2);
                        A(i, k + 2) -= p * r;
                    }
                    A(i, k + 1) -= p * q;
                    A(i, k) -= p;
                }
            }
        } while (nn >= 0 && l < nn - 1);
    }
    return true;
}

bool nh_eigenvalues(int n, double* a, double* wr, double* wi)
{
    double* v = (double*)malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
    if (v == NULL) return false;
    hessenberg(n, a, v);
    free(v);
    return hessenberg_qr(n, a, wr, wi);
}

bool nh_hessenberg_eigenvalues(int n, double* h, double* wr, double* wi)
{
    return hessenberg_qr(n, h, wr, wi);
}

/* --- the condition number: complex LU of a - lambda I, inverse iteration ----------------------- */
typedef struct {
    double re, im;
} Complex;

static Complex c_mul(Complex a, Complex b)
{
    return (Complex){a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re};
}

static Complex c_div(Complex a, Complex b)
{
    /* Smith's algorithm: no overflow for large b */
    if (fabs(b.re) >= fabs(b.im)) {
        double ratio = b.im / b.re, d = b.re + b.im * ratio;
        return (Complex){(a.re + a.im * ratio) / d, (a.im - a.re * ratio) / d};
    }
    double ratio = b.re / b.im, d = b.re * ratio + b.im;
    return (Complex){(a.re * ratio + a.im) / d, (a.im * ratio - a.re) / d};
}

static double c_abs(Complex a)
{
    return hypot(a.re, a.im);
}

/* |a|^2, for comparing moduli (no square root, no hypot) */
static double c_abs2(Complex a)
{
    return a.re * a.re + a.im * a.im;
}

double nh_norm(size_t count, const double* x)
{
    double largest = 0.0, sum = 0.0;
    for (size_t i = 0; i < count; i++) largest = fmax(largest, fabs(x[i]));
    if (largest == 0.0 || !isfinite(largest)) return largest;
    for (size_t i = 0; i < count; i++) {
        double scaled = x[i] / largest;
        sum += scaled * scaled;
    }
    return largest * sqrt(sum);
}

/* m = P^T L U in place (partial pivoting, row swaps in piv); a zero pivot becomes tiny (m is
 * singular to working precision at an eigenvalue: inverse iteration wants exactly that) */
static void lu(int n, Complex* m, int* piv, double tiny)
{
    for (int k = 0; k < n; k++) {
        int best = k;
        for (int i = k + 1; i < n; i++)
            if (c_abs2(m[(size_t)i * n + k]) > c_abs2(m[(size_t)best * n + k])) best = i;
        piv[k] = best;
        if (best != k)
            for (int j = 0; j < n; j++) {
                Complex swap = m[(size_t)k * n + j];
                m[(size_t)k * n + j] = m[(size_t)best * n + j];
                m[(size_t)best * n + j] = swap;
            }
        Complex pivot = m[(size_t)k * n + k];
        if (c_abs(pivot) < tiny) pivot = m[(size_t)k * n + k] = (Complex){tiny, 0.0};
        for (int i = k + 1; i < n; i++) {
            Complex f = c_div(m[(size_t)i * n + k], pivot);
            m[(size_t)i * n + k] = f;
            for (int j = k + 1; j < n; j++) {
                Complex product = c_mul(f, m[(size_t)k * n + j]);
                m[(size_t)i * n + j].re -= product.re;
                m[(size_t)i * n + j].im -= product.im;
            }
        }
    }
}

/* x <- m^-1 x (transposed: x <- m^-T x) with the factors of lu */
static void lu_solve(int n, const Complex* m, const int* piv, Complex* x, bool transposed)
{
    if (!transposed) {
        for (int k = 0; k < n; k++) {
            Complex swap = x[k];
            x[k] = x[piv[k]];
            x[piv[k]] = swap;
        }
        for (int i = 0; i < n; i++)
            for (int j = 0; j < i; j++) {
                Complex product = c_mul(m[(size_t)i * n + j], x[j]);
                x[i].re -= product.re;
                x[i].im -= product.im;
            }
        for (int i = n - 1; i >= 0; i--) {
            for (int j = i + 1; j < n; j++) {
                Complex product = c_mul(m[(size_t)i * n + j], x[j]);
                x[i].re -= product.re;
                x[i].im -= product.im;
            }
            x[i] = c_div(x[i], m[(size_t)i * n + i]);
        }
        return;
    }
    for (int i = 0; i < n; i++) { /* U^T w = x */
        for (int j = 0; j < i; j++) {
            Complex product = c_mul(m[(size_t)j * n + i], x[j]);
            x[i].re -= product.re;
            x[i].im -= product.im;
        }
        x[i] = c_div(x[i], m[(size_t)i * n + i]);
    }
    for (int i = n - 1; i >= 0; i--) /* L^T v = w */
        for (int j = i + 1; j < n; j++) {
            Complex product = c_mul(m[(size_t)j * n + i], x[j]);
            x[i].re -= product.re;
            x[i].im -= product.im;
        }
    for (int k = n - 1; k >= 0; k--) {
        Complex swap = x[k];
        x[k] = x[piv[k]];
        x[piv[k]] = swap;
    }
}

static double normalize(int n, Complex* x)
{
    double largest = 0.0, sum = 0.0;
    for (int i = 0; i < n; i++) largest = fmax(largest, fmax(fabs(x[i].re), fabs(x[i].im)));
    for (int i = 0; i < n && largest > 0.0; i++) {
        double re = x[i].re / largest, im = x[i].im / largest;
        sum += re * re + im * im;
    }
    double norm = largest * sqrt(sum);
    if (norm == 0.0 || !isfinite(norm)) return 0.0;
    for (int i = 0; i < n; i++) {
        x[i].re /= norm;
        x[i].im /= norm;
    }
    return norm;
}

double nh_eigenvalue_condition(int n, const double* a, double re, double im)
{
    if (n <= 0) return INFINITY;
    double lambda = hypot(re, im), frobenius = nh_norm((size_t)n * (size_t)n, a);
    if (lambda == 0.0) return INFINITY;
    Complex* m = (Complex*)malloc(sizeof(Complex) * ((size_t)n * (size_t)n + 2 * (size_t)n));
    int* piv = (int*)malloc(sizeof(int) * (size_t)n);
    if (m == NULL || piv == NULL) {
        free(m);
        free(piv);
        return INFINITY;
    }
    Complex *x = m + (size_t)n * (size_t)n, *y = x + n;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) m[(size_t)i * n + j] = (Complex){A(i, j) - (i == j ? re : 0.0), i == j ? -im : 0.0};
    lu(n, m, piv, DBL_EPSILON * frobenius);
    /* two steps of inverse iteration from a generic start: the computed lambda is within rounding
     * of the eigenvalue, so the first step already amplifies its eigenvector by ~1 / eps */
    bool finite = true;
    for (int i = 0; i < n; i++) x[i] = y[i] = (Complex){1.0 + 0.1 * sin(i + 1.0), 0.1 * cos(i + 1.0)};
    for (int step = 0; step < 2; step++) {
        lu_solve(n, m, piv, x, false);
        lu_solve(n, m, piv, y, true);
        finite = finite && normalize(n, x) > 0.0 && normalize(n, y) > 0.0;
    }
    Complex yx = {0.0, 0.0};
    for (int i = 0; i < n; i++) {
        Complex product = c_mul(y[i], x[i]);
        yx.re += product.re;
        yx.im += product.im;
    }
    free(m);
    free(piv);
    double overlap = c_abs(yx);
    if (!finite || overlap == 0.0) return INFINITY;
    return frobenius / (lambda * overlap);
}

double nh_hessenberg_eigenvector_tail(int n, const double* h, int stride, double re, double im)
{
    if (n <= 0) return INFINITY;
    Complex* m = (Complex*)malloc(sizeof(Complex) * ((size_t)n * (size_t)n + 2 * (size_t)n));
    bool* swapped = (bool*)malloc(sizeof(bool) * (size_t)n);
    if (m == NULL || swapped == NULL) {
        free(m);
        free(swapped);
        return INFINITY;
    }
    Complex *factor = m + (size_t)n * (size_t)n, *x = factor + n;
    double norm = 0.0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double v = j >= i - 1 ? h[(size_t)i * (size_t)stride + (size_t)j] : 0.0;
            norm += fabs(v);
            m[(size_t)i * n + j] = (Complex){v - (i == j ? re : 0.0), i == j ? -im : 0.0};
        }
    double tiny = DBL_EPSILON * fmax(norm, DBL_MIN);
    /* LU with partial pivoting of the Hessenberg h - lambda I: one row below the diagonal to
     * eliminate per column, the rows k and k + 1 swapped where that pivots; a zero pivot becomes
     * tiny (singular at an eigenvalue: inverse iteration wants exactly that) */
    for (int k = 0; k < n; k++) {
        swapped[k] = k + 1 < n && c_abs(m[(size_t)(k + 1) * n + k]) > c_abs(m[(size_t)k * n + k]);
        if (swapped[k])
            for (int j = k; j < n; j++) {
                Complex swap = m[(size_t)k * n + j];
                m[(size_t)k * n + j] = m[(size_t)(k + 1) * n + j];
                m[(size_t)(k + 1) * n + j] = swap;
            }
        if (c_abs(m[(size_t)k * n + k]) < tiny) m[(size_t)k * n + k] = (Complex){tiny, 0.0};
        if (k + 1 == n) break;
        factor[k] = c_div(m[(size_t)(k + 1) * n + k], m[(size_t)k * n + k]);
        for (int j = k + 1; j < n; j++) {
            Complex product = c_mul(factor[k], m[(size_t)k * n + j]);
            m[(size_t)(k + 1) * n + j].re -= product.re;
            m[(size_t)(k + 1) * n + j].im -= product.im;
        }
    }
    /* two steps of inverse iteration from a generic start (as nh_eigenvalue_condition) */
    bool finite = true;
    for (int i = 0; i < n; i++) x[i] = (Complex){1.0 + 0.1 * sin(i + 1.0), 0.1 * cos(i + 1.0)};
    for (int step = 0; step < 2; step++) {
        for (int k = 0; k + 1 < n; k++) {
            if (swapped[k]) {
                Complex swap = x[k];
                x[k] = x[k + 1];
                x[k + 1] = swap;
            }
            Complex product = c_mul(factor[k], x[k]);
            x[k + 1].re -= product.re;
            x[k + 1].im -= product.im;
        }
        for (int i = n - 1; i >= 0; i--) {
            for (int j = i + 1; j < n; j++) {
                Complex product = c_mul(m[(size_t)i * n + j], x[j]);
                x[i].re -= product.re;
                x[i].im -= product.im;
            }
            x[i] = c_div(x[i], m[(size_t)i * n + i]);
        }
        finite = finite && normalize(n, x) > 0.0;
    }
    double tail = finite ? c_abs(x[n - 1]) : INFINITY;
    free(m);
    free(swapped);
    return tail;
}
