// The band LU of band_lu.hpp: LAPACK's dgbtf2 and dgbtrs, step by step.

#include "band_lu.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>

namespace gantry {

// dgbtf2: for each column, the pivot (the first largest |value| on and below the diagonal), the
// interchange of the rows over the columns it reaches so far, the multipliers (scaled by the
// reciprocal of the pivot, as dscal does) and the rank-one update of the band (as dger: columns
// with a zero entry in the pivot row skipped).
int band_lu_factor(double* ab, int ldab, int n, int kl, int ku, int* ipiv) {
  const int kv = kl + ku;
  const auto at = [&](int row_in_band, int col) -> double& {
    return ab[static_cast<std::size_t>(col) * ldab + row_in_band];
  };
  // Fill-in rows of columns ku + 1 .. kv - 1 start at zero.
  for (int j = ku + 1; j < std::min(kv, n); ++j) {
    for (int i = kv - j; i < kl; ++i) at(i, j) = 0.0;
  }
  int info = 0;
  int ju = 0;  // last column touched by the interchanges so far
  for (int j = 0; j < n; ++j) {
    if (j + kv < n) {
      for (int i = 0; i < kl; ++i) at(i, j + kv) = 0.0;
    }
    // The pivot: the first largest |value| on and below the diagonal.
    const int km = std::min(kl, n - 1 - j);
    int jp = 0;
    double largest = std::fabs(at(kv, j));
    for (int t = 1; t <= km; ++t) {
      const double v = std::fabs(at(kv + t, j));
      if (v > largest) {
        largest = v;
        jp = t;
      }
    }
    ipiv[j] = jp + j + 1;
    if (at(kv + jp, j) == 0.0) {
      if (info == 0) info = j + 1;
      continue;
    }
    ju = std::max(ju, std::min(j + ku + jp, n - 1));
    if (jp != 0) {
      // Rows j and j + jp, columns j .. ju: in band storage a row steps by ldab - 1.
      for (int c = 0; c <= ju - j; ++c) std::swap(at(kv + jp - c, j + c), at(kv - c, j + c));
    }
    if (km > 0) {
      const double r = 1.0 / at(kv, j);
      for (int t = 1; t <= km; ++t) at(kv + t, j) *= r;
      for (int c = 1; c <= ju - j; ++c) {
        const double y = at(kv - c, j + c);
        if (y == 0.0) continue;
        const double minus_y = -y;
        for (int t = 1; t <= km; ++t) at(kv + t - c, j + c) += at(kv + t, j) * minus_y;
      }
    }
  }
  return info;
}

// dgbtrs: L (the interchanges and eliminations in the order of the factorisation, columns with a
// zero pivot-row entry skipped as dger does), then U by back substitution (as dtbsv); transposed,
// U^T forward, then L^T (as dgemv: the dot product first, then subtracted) and the interchanges
// in reverse order. (One pass over the factors per right-hand side: solving them together in
// blocks took more instructions, the per-column loops being short.)
void band_lu_solve(const double* ab, int ldab, int n, int kl, int ku, const int* ipiv, double* b,
                   int nrhs, bool transpose) {
  const int kv = kl + ku;
  const auto at = [&](int row_in_band, int col) {
    return ab[static_cast<std::size_t>(col) * ldab + row_in_band];
  };
  const std::size_t ldb = static_cast<std::size_t>(n);
  if (!transpose) {
    // L: the row interchanges and eliminations in the order of the factorisation.
    for (int j = 0; j + 1 < n && kl > 0; ++j) {
      const int lm = std::min(kl, n - 1 - j);
      const int l = ipiv[j] - 1;
      for (int c = 0; c < nrhs; ++c) {
        double* x = b + c * ldb;
        if (l != j) std::swap(x[l], x[j]);
        const double xj = x[j];
        if (xj == 0.0) continue;
        for (int t = 0; t < lm; ++t) x[j + 1 + t] -= at(kv + 1 + t, j) * xj;
      }
    }
    // U: back substitution by columns.
    for (int c = 0; c < nrhs; ++c) {
      double* x = b + c * ldb;
      for (int j = n - 1; j >= 0; --j) {
        if (x[j] == 0.0) continue;
        x[j] /= at(kv, j);
        const double xj = x[j];
        for (int i = j - 1; i >= std::max(0, j - kv); --i) x[i] -= xj * at(kv + i - j, j);
      }
    }
    return;
  }
  // U^T: forward substitution by rows of U^T (columns of U).
  for (int c = 0; c < nrhs; ++c) {
    double* x = b + c * ldb;
    for (int j = 0; j < n; ++j) {
      double sum = x[j];
      for (int i = std::max(0, j - kv); i < j; ++i) sum -= at(kv + i - j, j) * x[i];
      x[j] = sum / at(kv, j);
    }
  }
  // L^T: the eliminations transposed, then the interchanges, in reverse order.
  for (int j = n - 2; j >= 0 && kl > 0; --j) {
    const int lm = std::min(kl, n - 1 - j);
    const int l = ipiv[j] - 1;
    for (int c = 0; c < nrhs; ++c) {
      double* x = b + c * ldb;
      // As dgemv: the dot product first, then subtracted.
      double dot = 0.0;
      for (int t = 0; t < lm; ++t) dot += x[j + 1 + t] * at(kv + 1 + t, j);
      x[j] -= dot;
      if (l != j) std::swap(x[l], x[j]);
    }
  }
}

}  // namespace gantry
