#pragma once
// LU factorisation with partial pivoting of a band matrix, and the solves with it, in LAPACK's
// band storage (internal to core: the interpolation's banded system, docs/math.md). The steps
// are LAPACK's unblocked dgbtf2 and dgbtrs written out, the same operations in the same order,
// so the factors and solutions are LAPACK's to the last bit (tests/core/band_lu_test.cpp
// compares them). Written out because at this problem's sizes (a band of about 15, 3 to 100
// right-hand sides) the reference BLAS calls LAPACK makes per column cost more than their
// arithmetic: the factorisation took a fifth of a planner evaluation through dgbtrf, the solves
// a third through dgbtrs.
//
// Storage: column j of the n x n matrix A is column j of `ab` (leading dimension ldab >= 2 kl +
// ku + 1); A(i, j) is ab[kl + ku + i - j + j * ldab] for max(0, j - ku) <= i <= min(n - 1, j +
// kl). The first kl rows of `ab` receive the fill-in of the interchanges.

namespace gantry {

// Factorises A in place into L U (U with kl + ku superdiagonals, L's multipliers below the
// diagonal, the interchanges in ipiv, 1-based as LAPACK's). Returns 0, or the 1-based column of
// the first exactly zero pivot (A is singular; the factorisation went on, as LAPACK's does).
int band_lu_factor(double* ab, int ldab, int n, int kl, int ku, int* ipiv);

// Solves A X = B, or A^T X = B, for the nrhs columns of B (column-major, leading dimension n),
// overwritten by X, with the factors of band_lu_factor.
void band_lu_solve(const double* ab, int ldab, int n, int kl, int ku, const int* ipiv, double* b,
                   int nrhs, bool transpose);

}  // namespace gantry
