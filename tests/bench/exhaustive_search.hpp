#pragma once
// The slow exhaustive reference for the planner's quality tables: many random starting shapes,
// each searched by a derivative-free method on the shape-and-scale objective (the total time of
// the shape made exactly tight) with long budgets, then polished by SLSQP (forward differences)
// on the constrained formulation. Shared by planner_bench and point_to_point_bench.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <random>
#include <vector>

#include "gantry/planner.hpp"
#include "gantry/timing.hpp"

namespace gantry::bench {

struct ExhaustiveSearch {
  TimingProblem* p;
  std::vector<double> g1;
  double best = std::numeric_limits<double>::infinity();
  double scale = 1.0;

  // Shape-and-scale objective: the total time of the shape made exactly tight.
  double scaled_time(const double* x) {
    std::vector<double> xv(x, x + p->variables());
    if (!p->evaluate(xv, nullptr)) return 1e30;
    const double t = p->tight_scale() * p->total_time(xv);
    best = std::min(best, t);
    return t;
  }

  static double dfo_objective(unsigned, const double* x, double*, void* d) {
    auto* s = static_cast<ExhaustiveSearch*>(d);
    return s->scaled_time(x) * s->scale;
  }
  static double epi_objective(unsigned n, const double* x, double* grad, void* d) {
    auto* s = static_cast<ExhaustiveSearch*>(d);
    double f = 0.0;
    for (unsigned i = 0; i < n; ++i) {
      const double t = static_cast<int>(i) < s->p->segments()
                           ? s->p->reference_time() * std::exp(x[i]) * s->scale
                           : 0.0;
      f += t;
      if (grad) grad[i] = t;
    }
    return f;
  }
  static void epi_constraints(unsigned m, double* res, unsigned n, const double* x, double* grad,
                              void* d) {
    auto* s = static_cast<ExhaustiveSearch*>(d);
    std::vector<double> xv(x, x + n);
    (void)s->p->evaluate(xv, res);
    s->best = std::min(s->best, s->p->tight_scale() * s->p->total_time(xv));
    if (!grad) return;
    const double h = 1e-7;
    s->g1.resize(m);
    for (unsigned j = 0; j < n; ++j) {
      xv[j] += h;
      (void)s->p->evaluate(xv, s->g1.data());
      for (unsigned i = 0; i < m; ++i) grad[i * n + j] = (s->g1[i] - res[i]) / h;
      xv[j] -= h;
    }
  }
};

// The via points with the planner's virtual ones (the method's missing number plus the extra
// ones asked for), spread over the longest chords and evenly on them, as the planner does.
inline Eigen::MatrixXd with_virtual_points(const PlanRequest& req, std::vector<int>& rows) {
  const int pts = static_cast<int>(req.via_points.rows());
  const int add = std::max(0, min_via_points(req.method) - pts) + req.options.extra_virtual_points;
  std::vector<int> per(pts - 1, 0);
  for (int i = 0; i < add; ++i) {
    int best = 0;
    for (int k = 1; k + 1 < pts; ++k) {
      const double ck = (req.via_points.row(k + 1) - req.via_points.row(k)).norm();
      const double cb = (req.via_points.row(best + 1) - req.via_points.row(best)).norm();
      if (ck / (per[k] + 1) > cb / (per[best] + 1)) best = k;
    }
    ++per[best];
  }
  Eigen::MatrixXd via(pts + add, req.via_points.cols());
  rows.clear();
  int row = 0;
  for (int k = 0; k + 1 < pts; ++k) {
    via.row(row++) = req.via_points.row(k);
    for (int i = 1; i <= per[k]; ++i) {
      const double s = static_cast<double>(i) / (per[k] + 1);
      rows.push_back(row);
      via.row(row++) = (1 - s) * req.via_points.row(k) + s * req.via_points.row(k + 1);
    }
  }
  via.row(row) = req.via_points.row(pts - 1);
  return via;
}

// Best total time found from `starts` random starting shapes, each given `dfo_evaluations`
// twice and 500 SLSQP iterations.
inline double exhaustive(const PlanRequest& req, int starts, int* evaluations,
                         int dfo_evaluations = 4000) {
  std::vector<int> vrows;
  const Eigen::MatrixXd via = with_virtual_points(req, vrows);
  std::vector<double> T0(via.rows() - 1, 1.0);
  TimingProblem p;
  (void)p.setup(req.method, via, vrows, req.start, req.end, req.limits, T0);
  ExhaustiveSearch s{&p, {}};
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> ut(-1.5, 1.5), up(-0.3, 0.3);
  const int nv = p.variables();
  std::vector<double> lb(nv), ub(nv);
  for (int i = 0; i < nv; ++i) {
    lb[i] = p.lower_bound(i);
    ub[i] = p.upper_bound(i);
  }
  for (int st = 0; st < starts; ++st) {
    std::vector<double> x(nv);
    for (int i = 0; i < nv; ++i) x[i] = i < p.segments() ? ut(rng) : up(rng);
    const nlopt::algorithm dfo = st % 2 == 0 ? nlopt::LN_SBPLX : nlopt::LN_COBYLA;
    for (int pass = 0; pass < 2; ++pass) {
      nlopt::opt o(dfo, nv);
      o.set_lower_bounds(lb);
      o.set_upper_bounds(ub);
      o.set_min_objective(ExhaustiveSearch::dfo_objective, &s);
      o.set_xtol_rel(1e-12);
      o.set_maxeval(dfo_evaluations);
      double f;
      try {
        o.optimize(x, f);
      } catch (...) {
      }
    }
    // Make the shape tight, then polish it with SLSQP on the constrained formulation.
    (void)p.evaluate(x, nullptr);
    const double lam = p.tight_scale();
    for (int k = 0; k < p.segments(); ++k) x[k] += std::log(lam);
    s.scale = 1.0 / p.total_time(x);
    nlopt::opt o(nlopt::LD_SLSQP, nv);
    o.set_lower_bounds(lb);
    o.set_upper_bounds(ub);
    o.set_min_objective(ExhaustiveSearch::epi_objective, &s);
    o.add_inequality_mconstraint(ExhaustiveSearch::epi_constraints, &s,
                                 std::vector<double>(p.constraints(), 1e-12));
    o.set_ftol_rel(1e-14);
    o.set_maxeval(500);
    double f;
    try {
      o.optimize(x, f);
    } catch (...) {
    }
    s.scale = 1.0;
  }
  *evaluations = p.evaluations();
  return s.best;
}

}  // namespace gantry::bench
