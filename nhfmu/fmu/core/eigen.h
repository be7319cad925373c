/* The eigenvalues of a small dense real matrix, with no library: balancing (powers of 2),
 * Householder reduction to upper Hessenberg form and the Francis double-shift QR iteration on it
 * (the algorithm of EISPACK's balanc / orthes / hqr, written for this core), and the condition
 * number of one eigenvalue from its right and left eigenvectors (inverse iteration).
 * Matrices are row-major, n x n. */
#ifndef NH_EIGEN_H
#define NH_EIGEN_H

#include <stdbool.h>
#include <stddef.h>

#include "nh_common.h"

/* QR sweeps one eigenvalue (or pair) may take before the iteration is declared failed */
#define NH_EIGEN_MAX_SWEEPS 200

/* The 2-norm of the count values x (the Frobenius norm of a matrix), scaled by the largest
 * modulus: no overflow or underflow, and no hypot per value */
NH_API double nh_norm(size_t count, const double* x);
/* Balance a in place (a similarity by a diagonal of powers of 2, exact in floating point). */
NH_API void nh_balance(int n, double* a);
/* The eigenvalues wr + i wi of a (overwritten; balance it first); false where the QR iteration
 * does not converge. Complex pairs come as consecutive entries, positive imaginary part first. */
NH_API bool nh_eigenvalues(int n, double* a, double* wr, double* wi);
/* The relative condition number ||a||_F ||x|| ||y|| / (|lambda| |y^T x|) of the simple eigenvalue
 * lambda = re + i im of a (x, y its right and left eigenvectors), i.e. the relative change of
 * lambda per relative change of a. Infinite where lambda is 0, (numerically) defective, or
 * out of memory. */
NH_API double nh_eigenvalue_condition(int n, const double* a, double re, double im);

#endif
