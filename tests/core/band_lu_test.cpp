// The written-out band LU (core/src/band_lu.hpp) against LAPACK's dgbtrf and dgbtrs: random
// band matrices of the interpolation's shapes and others (narrow and wide bands, sizes 1 to
// 200, pivoting forced by small diagonals, exactly singular ones), factors, pivots and solutions
// of both transposes compared bit for bit.

#include "band_lu.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <utility>
#include <vector>

extern "C" {
void dgbtrf_(const int* m, const int* n, const int* kl, const int* ku, double* ab, const int* ldab,
             int* ipiv, int* info);
void dgbtrs_(const char* trans, const int* n, const int* kl, const int* ku, const int* nrhs,
             const double* ab, const int* ldab, const int* ipiv, double* b, const int* ldb,
             int* info, std::size_t trans_len);
}

namespace gantry {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

struct Tally {
  int cases = 0, singular = 0, pivoted = 0;
};

// One random band matrix of n, kl, ku (mode 0 plain, 1 small diagonal: pivots, 2 a zero column,
// 3 small integers), factorised and solved both ways by ours and by LAPACK, compared bit for
// bit.
void compare_with_lapack(std::mt19937& rng, int n, int kl, int ku, int mode, int c, Tally& t) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int ldab = 2 * kl + ku + 1;
  std::vector<double> ab(static_cast<std::size_t>(ldab) * n, 0.0);
  for (int j = 0; j < n; ++j) {
    for (int i = std::max(0, j - ku); i <= std::min(n - 1, j + kl); ++i) {
      double v = mode == 3 ? static_cast<double>(static_cast<int>(rng() % 7) - 3) : u(rng);
      if (mode == 1 && i == j) v *= 1e-6;
      if (mode == 2 && j == n / 2) v = 0.0;
      ab[static_cast<std::size_t>(j) * ldab + kl + ku + i - j] = v;
    }
  }
  std::vector<double> ours = ab, theirs = ab;
  std::vector<int> our_piv(n), their_piv(n);
  const int our_info = band_lu_factor(ours.data(), ldab, n, kl, ku, our_piv.data());
  int their_info = 0;
  dgbtrf_(&n, &n, &kl, &ku, theirs.data(), &ldab, their_piv.data(), &their_info);
  ASSERT_EQ(our_info, their_info) << "case " << c;
  ASSERT_EQ(our_piv, their_piv) << "case " << c;
  for (std::size_t i = 0; i < ours.size(); ++i) {
    ASSERT_TRUE(same_bits(ours[i], theirs[i])) << "case " << c << " entry " << i;
  }
  for (int j = 0; j < n; ++j) t.pivoted += our_piv[j] != j + 1;
  if (our_info != 0) {
    ++t.singular;
    return;
  }
  const int nrhs = 1 + static_cast<int>(rng() % 5);
  for (bool transpose : {false, true}) {
    std::vector<double> b(static_cast<std::size_t>(n) * nrhs);
    for (double& x : b) x = c % 5 == 0 && rng() % 3 == 0 ? 0.0 : u(rng);
    std::vector<double> x_ours = b, x_theirs = b;
    band_lu_solve(ours.data(), ldab, n, kl, ku, our_piv.data(), x_ours.data(), nrhs, transpose);
    int info = 0;
    const char trans = transpose ? 'T' : 'N';
    dgbtrs_(&trans, &n, &kl, &ku, &nrhs, theirs.data(), &ldab, their_piv.data(), x_theirs.data(),
            &n, &info, 1);
    ASSERT_EQ(info, 0);
    for (std::size_t i = 0; i < b.size(); ++i) {
      ASSERT_TRUE(same_bits(x_ours[i], x_theirs[i]))
          << "case " << c << (transpose ? " transposed" : "") << " entry " << i << ": " << x_ours[i]
          << " vs " << x_theirs[i];
    }
  }
  ++t.cases;
}

TEST(BandLu, FactorsAndSolvesAsLapackBitForBit) {
  std::mt19937 rng(20240611);
  Tally t;
  for (int c = 0; c < 600; ++c) {
    const int n = 1 + static_cast<int>(rng() % 200);
    const int kl = static_cast<int>(rng() % 9), ku = static_cast<int>(rng() % 9);
    compare_with_lapack(rng, n, kl, ku, c % 4, c, t);
    if (HasFatalFailure()) return;
  }
  // The sweep exercised what it is for.
  EXPECT_GT(t.cases, 400);
  EXPECT_GT(t.singular, 50);
  EXPECT_GT(t.pivoted, 1000);
}

// The two shapes band_lu.cpp compiles with fixed widths (434's 4 / 2, a 5455 window's 5 / 3),
// at every size from 1 (narrower than the band) to past the band's reach, every mode.
TEST(BandLu, TheFixedWidthShapesAreLapacksToo) {
  std::mt19937 rng(20261217);
  Tally t;
  int c = 0;
  for (const auto& [kl, ku] : {std::pair{4, 2}, std::pair{5, 3}}) {
    for (int n = 1; n <= 40; ++n) {
      for (int mode = 0; mode < 4; ++mode, ++c) {
        compare_with_lapack(rng, n, kl, ku, mode, c, t);
        if (HasFatalFailure()) return;
      }
    }
  }
  EXPECT_GT(t.cases, 200);
  EXPECT_GT(t.singular, 20);
  EXPECT_GT(t.pivoted, 200);
}

TEST(BandLu, ReportsTheFirstZeroPivot) {
  // Diagonal 2 x 2 blocks, the third column zero: LAPACK's info is its 1-based column.
  const int n = 4, kl = 1, ku = 1, ldab = 2 * kl + ku + 1;
  std::vector<double> ab(static_cast<std::size_t>(ldab) * n, 0.0);
  const auto set = [&](int i, int j, double v) {
    ab[static_cast<std::size_t>(j) * ldab + kl + ku + i - j] = v;
  };
  set(0, 0, 1.0);
  set(1, 1, 1.0);
  set(3, 3, 1.0);
  std::vector<int> piv(n);
  EXPECT_EQ(band_lu_factor(ab.data(), ldab, n, kl, ku, piv.data()), 3);
}

}  // namespace
}  // namespace gantry
