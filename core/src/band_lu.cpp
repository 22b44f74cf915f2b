// The band LU of band_lu.hpp: LAPACK's dgbtf2 and dgbtrs, step by step.
//
// The steps are written once, as templates on the band widths: the interpolation's two common
// shapes (kl = 4, ku = 2 for the 434 chain; kl = 5, ku = 3 for a 5455 window) are instantiated
// with the widths known at compile time, so the short inner loops are unrolled and the band's
// index arithmetic folds; every other shape runs the same template with the widths at run time.
// The operations and their order are the same in both, so the results are too, bit for bit
// (tests/core/band_lu_test.cpp checks both against LAPACK).

#include "band_lu.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>

namespace gantry {

namespace {

// The band widths, fixed (KL >= 0) or at run time (KL < 0).
template <int KL, int KU>
struct Widths {
  static constexpr bool fixed = KL >= 0;
  int kl_, ku_, ldab_;
  constexpr int kl() const { return fixed ? KL : kl_; }
  constexpr int ku() const { return fixed ? KU : ku_; }
  constexpr int kv() const { return kl() + ku(); }
  constexpr int ldab() const { return fixed ? 2 * KL + KU + 1 : ldab_; }
};

// dgbtf2: for each column, the pivot (the first largest |value| on and below the diagonal), the
// interchange of the rows over the columns it reaches so far, the multipliers (scaled by the
// reciprocal of the pivot, as dscal does) and the rank-one update of the band (as dger: columns
// with a zero entry in the pivot row skipped).
template <class W>
int factor(W wd, double* ab, int n, int* ipiv) {
  const int kl = wd.kl(), ku = wd.ku(), kv = wd.kv();
  const auto at = [&](int row_in_band, int col) -> double& {
    return ab[static_cast<std::size_t>(col) * wd.ldab() + row_in_band];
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
// in reverse order. All right-hand sides are carried through each column of the factors
// together: their chains of dependent operations are independent of each other, so they overlap.
template <class W>
void solve(W wd, const double* __restrict ab, int n, const int* __restrict ipiv,
           double* __restrict b, int nrhs, bool transpose) {
  const int kl = wd.kl(), kv = wd.kv();
  const auto at = [&](int row_in_band, int col) {
    return ab[static_cast<std::size_t>(col) * wd.ldab() + row_in_band];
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
        if (lm == kl) {
          for (int t = 0; t < kl; ++t) x[j + 1 + t] -= at(kv + 1 + t, j) * xj;
        } else {
          for (int t = 0; t < lm; ++t) x[j + 1 + t] -= at(kv + 1 + t, j) * xj;
        }
      }
    }
    // U: back substitution by columns, all right-hand sides at each column (each one's
    // operations in the same order as alone; the columns' division and update chains overlap).
    for (int j = n - 1; j >= 0; --j) {
      const int i0 = std::max(0, j - kv);
      const double d = at(kv, j);
      for (int c = 0; c < nrhs; ++c) {
        double* x = b + c * ldb;
        if (x[j] == 0.0) continue;
        x[j] /= d;
        const double xj = x[j];
        if (j >= kv) {
          for (int i = j - 1; i >= j - kv; --i) x[i] -= xj * at(kv + i - j, j);
        } else {
          for (int i = j - 1; i >= i0; --i) x[i] -= xj * at(kv + i - j, j);
        }
      }
    }
    return;
  }
  // U^T: forward substitution by rows of U^T (columns of U), all right-hand sides at each row.
  for (int j = 0; j < n; ++j) {
    const double d = at(kv, j);
    for (int c = 0; c < nrhs; ++c) {
      double* x = b + c * ldb;
      double sum = x[j];
      if (j >= kv) {
        for (int i = j - kv; i < j; ++i) sum -= at(kv + i - j, j) * x[i];
      } else {
        for (int i = 0; i < j; ++i) sum -= at(kv + i - j, j) * x[i];
      }
      x[j] = sum / d;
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
      if (lm == kl) {
        for (int t = 0; t < kl; ++t) dot += x[j + 1 + t] * at(kv + 1 + t, j);
      } else {
        for (int t = 0; t < lm; ++t) dot += x[j + 1 + t] * at(kv + 1 + t, j);
      }
      x[j] -= dot;
      if (l != j) std::swap(x[l], x[j]);
    }
  }
}

bool is(int kl, int ku, int ldab, int KL, int KU) {
  return kl == KL && ku == KU && ldab == 2 * KL + KU + 1;
}

}  // namespace

int band_lu_factor(double* ab, int ldab, int n, int kl, int ku, int* ipiv) {
  if (is(kl, ku, ldab, 4, 2)) return factor(Widths<4, 2>{}, ab, n, ipiv);
  if (is(kl, ku, ldab, 5, 3)) return factor(Widths<5, 3>{}, ab, n, ipiv);
  return factor(Widths<-1, -1>{kl, ku, ldab}, ab, n, ipiv);
}

void band_lu_solve(const double* ab, int ldab, int n, int kl, int ku, const int* ipiv, double* b,
                   int nrhs, bool transpose) {
  if (is(kl, ku, ldab, 4, 2)) return solve(Widths<4, 2>{}, ab, n, ipiv, b, nrhs, transpose);
  if (is(kl, ku, ldab, 5, 3)) return solve(Widths<5, 3>{}, ab, n, ipiv, b, nrhs, transpose);
  solve(Widths<-1, -1>{kl, ku, ldab}, ab, n, ipiv, b, nrhs, transpose);
}

}  // namespace gantry
