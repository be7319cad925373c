/* The eigenvalues of a small dense real matrix, with no library: balancing (powers of 2),
 * Householder reduction to upper Hessenberg form and the Francis double-shift QR iteration on it
 * (the algorithm of EISPACK's balanc / orthes / hqr, written for this core), the condition
 * number of one eigenvalue from its right and left eigenvectors (inverse iteration), and for
 * Arnoldi's method the last component of an eigenvector of its Hessenberg matrix.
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
/* The same for a that is upper Hessenberg already (its QR iteration alone). */
NH_API bool nh_hessenberg_eigenvalues(int n, double* h, double* wr, double* wi);
/* |y_n| / ||y|| for the eigenvector y of the upper Hessenberg h (row i at h + i stride; entries
 * below the subdiagonal ignored) at its eigenvalue re + i im, by inverse iteration: times the
 * next subdiagonal element of Arnoldi's method, the residual of the Ritz pair. Infinite where
 * not finite, or out of memory. */
NH_API double nh_hessenberg_eigenvector_tail(int n, const double* h, int stride, double re, double im);
/* The relative condition number ||a||_F ||x|| ||y|| / (|lambda| |y^T x|) of the simple eigenvalue
 * lambda = re + i im of a (x, y its right and left eigenvectors), i.e. the relative change of
 * lambda per relative change of a. Infinite where lambda is 0, (numerically) defective, or
 * out of memory. */
NH_API double nh_eigenvalue_condition(int n, const double* a, double re, double im);

#endif
