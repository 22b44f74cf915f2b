// The point-to-point tables of docs/planning.md: rest-to-rest moves between random points of a
// 600 x 400 x 200 mm workspace with random limits, planned by plan_time_optimal (the S-curve
// construction) and compared with the jerk-limited optimum (the closed-form S-curve of the
// slowest axis, what Ruckig returns) and, on every k-th move, with the search alone; then
// 3-point moves against the exhaustive search of planner_bench.
//
//   point_to_point_bench [--moves N] [--search-every K] [--three-point N] [--starts S]
//                        [--virtual-points N]
//
// N random moves per limit family (default 1000), the search on every K-th (default 20; 0: off),
// N 3-point moves (default 30; 0: off) with S starts of the exhaustive search (default 8), and
// with --virtual-points N the best the search's function space reaches with 2 ... N virtual via
// points (the hint of a table of optimised shapes, measured; slow).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "exhaustive_search.hpp"
#include "gantry/planner.hpp"
#include "gantry/s_curve.hpp"
#include "peers_moves.hpp"

namespace gantry {
namespace {

double now_ms() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Stats {
  std::vector<double> v;
  void add(double x) { v.push_back(x); }
  double quantile(double q) {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(std::min<double>(v.size() - 1, q * (v.size() - 1) + 0.5))];
  }
  double max() { return v.empty() ? std::nan("") : *std::max_element(v.begin(), v.end()); }
  double min() { return v.empty() ? std::nan("") : *std::min_element(v.begin(), v.end()); }
};

enum class Family { kSame, kPerAxis, kAsymmetric };
const char* family_name(Family f) {
  return f == Family::kSame ? "same on all axes"
                            : (f == Family::kPerAxis ? "per axis" : "per axis, asymmetric");
}

struct Generator {
  std::mt19937 rng;
  explicit Generator(unsigned seed) : rng(seed) {}
  double uni(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
  // Log-uniform, so that every decade of the ranges is as likely as any other.
  double logu(double lo, double hi) { return std::exp(uni(std::log(lo), std::log(hi))); }
  Eigen::RowVector3d point() { return {uni(0, 600), uni(0, 400), uni(0, 200)}; }
  AxisLimits symmetric() {
    const double v = logu(50, 1000), a = logu(500, 20000), j = logu(2000, 200000);
    return {-v, v, -a, a, -j, j};
  }
  AxisLimits asymmetric() {
    return {-logu(50, 1000),  logu(50, 1000),      -logu(500, 20000),
            logu(500, 20000), -logu(2000, 200000), logu(2000, 200000)};
  }
  Limits limits(Family f) {
    Limits l;
    if (f == Family::kSame) {
      l.axes.assign(3, symmetric());
    } else {
      for (int a = 0; a < 3; ++a)
        l.axes.push_back(f == Family::kPerAxis ? symmetric() : asymmetric());
    }
    return l;
  }
};

// Largest step of p, v, a and j across the inner knots (relative to the axis's limit for v, a,
// j; absolute for p), and the largest |jerk| at the two ends relative to the jerk limit.
struct Continuity {
  double p = 0, v = 0, a = 0, j = 0, end_jerk = 0;
};
Continuity continuity(const Trajectory& tr, const Limits& lim) {
  Continuity c;
  for (int ax = 0; ax < tr.axes(); ++ax) {
    const AxisLimits& l = lim.axes[ax];
    const double vs = std::max(l.v_max, -l.v_min), as = std::max(l.a_max, -l.a_min),
                 js = std::max(l.j_max, -l.j_min);
    for (int k = 1; k < tr.segments(); ++k) {
      const AxisState left = tr.state_in(k - 1, ax, tr.knot(k));
      const AxisState right = tr.state_in(k, ax, tr.knot(k));
      c.p = std::max(c.p, std::fabs(left.p - right.p));
      c.v = std::max(c.v, std::fabs(left.v - right.v) / vs);
      c.a = std::max(c.a, std::fabs(left.a - right.a) / as);
      c.j = std::max(c.j, std::fabs(left.j - right.j) / js);
    }
    c.end_jerk = std::max({c.end_jerk, std::fabs(tr.state(ax, 0.0).j) / js,
                           std::fabs(tr.state(ax, tr.duration()).j) / js});
  }
  return c;
}

void two_point_table(int moves, int search_every) {
  std::printf(
      "\n## Point-to-point moves: plan / jerk-limited optimum\n\n"
      "| limits | method | moves | median | worst | best | planning median / p99 / max [ms] | "
      "virtual points max | largest jerk step / J | largest end jerk / J | S-curve plans | "
      "search: moves, median, worst, fast / search worst |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (Family fam : {Family::kSame, Family::kPerAxis, Family::kAsymmetric}) {
    for (Method m : kAllMethods) {
      Generator gen(20240611u + static_cast<unsigned>(fam));
      Stats ratio, ms, search_ratio, vs_search;
      Continuity worst;
      int p2p = 0, refused = 0, virtual_max = 0;
      for (int i = 0; i < moves; ++i) {
        PlanRequest r;
        r.method = m;
        r.via_points.resize(2, 3);
        const Eigen::RowVector3d from = gen.point(), to = gen.point();
        r.via_points.row(0) = from;
        r.via_points.row(1) = to;
        r.limits = gen.limits(fam);
        const double t0 = now_ms();
        const Result<Plan> p = plan_time_optimal(r);
        ms.add(now_ms() - t0);
        if (!p || !check_limits(p.value().trajectory, r.limits)) {
          ++refused;
          continue;
        }
        const Plan& plan = p.value();
        const double opt = jerk_limited_optimum({from.data(), 3}, {to.data(), 3}, r.limits);
        ratio.add(plan.metrics.duration / opt);
        p2p += plan.source == PlanSource::kPointToPoint;
        virtual_max = std::max(virtual_max, plan.virtual_points);
        const Continuity c = continuity(plan.trajectory, r.limits);
        worst.j = std::max(worst.j, c.j);
        worst.end_jerk = std::max(worst.end_jerk, c.end_jerk);
        if (search_every > 0 && i % search_every == 0) {
          const Result<Plan> s = plan_by_search(r);
          if (s) {
            search_ratio.add(s.value().metrics.duration / opt);
            vs_search.add(plan.metrics.duration / s.value().metrics.duration);
          }
        }
      }
      std::printf(
          "| %s | %s | %d%s | %.4f | %.4f | %.4f | %.3f / %.3f / %.3f | %d | %.1e | %.1e | %d | "
          "%zu, %.3f, %.3f, %.4f |\n",
          family_name(fam), to_string(m), moves,
          refused ? (" (" + std::to_string(refused) + " failed)").c_str() : "", ratio.quantile(0.5),
          ratio.max(), ratio.min(), ms.quantile(0.5), ms.quantile(0.99), ms.max(), virtual_max,
          worst.j, worst.end_jerk, p2p, search_ratio.v.size(), search_ratio.quantile(0.5),
          search_ratio.max(), vs_search.max());
      std::fflush(stdout);
    }
  }
}

void three_point_table(int moves, int starts) {
  std::printf(
      "\n## 3-point moves (5455): plan / best of the exhaustive search\n\n"
      "| middle point | moves | median | worst | best | stop-and-go chosen | on the chord, "
      "S-curve | planning median / max [ms] | exhaustive evaluations, median |\n"
      "|---|---|---|---|---|---|---|---|---|\n");
  for (bool chord : {false, true}) {
    Generator gen(777u + (chord ? 1u : 0u));
    Stats ratio, ms, evals;
    int stop = 0, through = 0;
    for (int i = 0; i < moves; ++i) {
      PlanRequest r;
      r.method = Method::k5455;
      r.via_points.resize(3, 3);
      const Eigen::RowVector3d a = gen.point(), c = gen.point();
      const Eigen::RowVector3d b =
          chord ? Eigen::RowVector3d(a + gen.uni(0.1, 0.9) * (c - a)) : gen.point();
      r.via_points << a, b, c;
      r.limits = gen.limits(Family::kAsymmetric);
      const double t0 = now_ms();
      const Result<Plan> p = plan_time_optimal(r);
      ms.add(now_ms() - t0);
      if (!p) continue;
      int e = 0;
      const double best = bench::exhaustive(r, starts, &e, 2000);
      evals.add(e);
      ratio.add(p.value().metrics.duration / best);
      stop += p.value().source == PlanSource::kStopAndGo;
      through += p.value().source == PlanSource::kPointToPoint;
    }
    std::printf("| %s | %d | %.4f | %.4f | %.4f | %d | %d | %.3f / %.3f | %.0f |\n",
                chord ? "on the chord" : "anywhere", moves, ratio.quantile(0.5), ratio.max(),
                ratio.min(), stop, through, ms.quantile(0.5), ms.max(), evals.quantile(0.5));
    std::fflush(stdout);
  }
}

// The hint, measured: a table of globally optimised shapes with N virtual via points can
// at best give what an exhaustive search with N virtual points finds. For the four moves of
// PEERS.md with the Table 2 limits (collinear: the 1-D reduction is exact there), 5455, by N.
void virtual_point_optimum_table(int max_points, int starts) {
  std::printf(
      "\n## 5455 by number of virtual via points: best of the exhaustive search / jerk-limited "
      "optimum\n\n| virtual via points |");
  for (const bench::PeersMove& mv : bench::kPeersMoves) {
    std::printf(" (%g,%g,%g) |", mv.x, mv.y, mv.z);
  }
  std::printf(" search time, longest [s] |\n|---|---|---|---|---|---|\n");
  for (int n = 2; n <= max_points; ++n) {
    std::printf("| %d |", n);
    double longest = 0.0;
    for (const bench::PeersMove& mv : bench::kPeersMoves) {
      PlanRequest r;
      r.via_points.resize(2, 3);
      r.via_points << 0, 0, 0, mv.x, mv.y, mv.z;
      r.limits = Limits::symmetric(3, 225, 2400, 2400);
      r.options.extra_virtual_points = n - 2;
      const Eigen::RowVector3d to(mv.x, mv.y, mv.z), from(0, 0, 0);
      const double t_opt = jerk_limited_optimum({from.data(), 3}, {to.data(), 3}, r.limits);
      int e = 0;
      const double t0 = now_ms();
      const double best = bench::exhaustive(r, starts, &e, 2000);
      longest = std::max(longest, (now_ms() - t0) / 1000.0);
      std::printf(" %.4f |", best / t_opt);
      std::fflush(stdout);
    }
    std::printf(" %.1f |\n", longest);
  }
}

}  // namespace
}  // namespace gantry

int main(int argc, char** argv) {
  int moves = 1000, search_every = 20, three = 30, starts = 8, virtual_points = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const int v = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--moves") == 0) {
      moves = v;
    } else if (std::strcmp(argv[i], "--search-every") == 0) {
      search_every = v;
    } else if (std::strcmp(argv[i], "--three-point") == 0) {
      three = v;
    } else if (std::strcmp(argv[i], "--starts") == 0) {
      starts = v;
    } else if (std::strcmp(argv[i], "--virtual-points") == 0) {
      virtual_points = v;
    } else {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  if (moves > 0) gantry::two_point_table(moves, search_every);
  if (three > 0) gantry::three_point_table(three, starts);
  if (virtual_points >= 2) gantry::virtual_point_optimum_table(virtual_points, starts);
  return 0;
}
