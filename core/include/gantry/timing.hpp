#pragma once
// The timing problem of one interpolation job as a function of a plain vector of variables, so
// that any optimiser (the planner's, or the exhaustive search of the quality benchmark) can work
// on it. Variables: the logarithm of every segment duration (relative to a reference time), then
// the coordinates of every virtual via point (relative to their initial position, in units of a
// reference length). Constraints: one per segment, axis, derivative (v, a, j) and direction
// (towards the max and towards the min limit), written as g = (peak / limit)^(1/r) - 1 <= 0 with
// r the order of the derivative. The r-th root makes every constraint scale like 1 / lambda when
// all durations are multiplied by lambda (exactly so for a rest-to-rest job), so the constraints
// are equally well scaled for the optimiser and the tight scale is simply max(g) + 1.

#include <Eigen/Core>
#include <span>
#include <vector>

#include "gantry/executor.hpp"
#include "gantry/interpolation.hpp"
#include "gantry/method.hpp"
#include "gantry/planner.hpp"
#include "gantry/result.hpp"
#include "gantry/trajectory.hpp"

namespace gantry {

// What the planner's search phases need of a timing problem: variables x, constraints g(x) <= 0
// (one per segment, axis, derivative and direction, laid out segment by segment), the total time
// and the exact tight scale. TimingProblem is one interpolation; the windowed planner's problem
// (core/src/planning/windowed_problem.hpp) is a job cut into windows at via points.
class TimingModel {
 public:
  virtual ~TimingModel() = default;
  virtual int segments() const = 0;
  virtual int variables() const = 0;
  virtual int constraints() const = 0;
  // Whether a common shift of the log-durations is an exact time scaling.
  virtual bool scalable() const = 0;
  virtual double reference_time() const = 0;
  virtual double lower_bound(int i) const = 0;
  virtual double upper_bound(int i) const = 0;
  virtual double total_time(std::span<const double> x) const = 0;
  Status evaluate(std::span<const double> x, double* g) { return evaluate(x, g, nullptr); }
  virtual Status evaluate(std::span<const double> x, double* g, double* jacobian) = 0;
  virtual Status weighted_gradient(std::span<const double> weights, std::span<double> gradient) = 0;
  // The smoothed search's quantity in one pass, for models that can compute it without holding
  // every constraint and factorisation until a separate gradient call (the windowed problem:
  // its windows' softmax weights are a per-window softmax times one factor per window, so each
  // window's gradient is taken while it is evaluated). Evaluates x (one evaluation) and sets
  // `smoothed` = S_beta = lambda + log(sum_i exp(beta (g_i + 1 - lambda))) / beta, lambda the
  // tight scale, and, unless `gradient` is empty, gradient = d log(S_beta) / d x. Terms below
  // e^-40 of their part's largest are left out. Models that return false from
  // fuses_smoothed_gradient() refuse it; the search then calls evaluate() and
  // weighted_gradient().
  virtual bool fuses_smoothed_gradient() const { return false; }
  virtual Status evaluate_smoothed(std::span<const double> x, double beta, double& smoothed,
                                   std::span<double> gradient);
  virtual double tight_scale() const = 0;
  virtual double segment_ratio(int k) const = 0;
  double max_violation() const { return tight_scale() - 1.0; }
  virtual int evaluations() const = 0;

 protected:
  // The refusals weighted_gradient() shares: no successful evaluation yet, or wrong sizes.
  Status check_gradient_request(bool evaluated, std::span<const double> weights,
                                std::span<double> gradient) const;
};

class TimingProblem final : public TimingModel {
 public:
  // `via_points` holds the virtual rows already at their initial positions. `durations` is the
  // initial guess; it also fixes the reference time, so x = 0 means "the initial guess".
  Status setup(Method method, const Eigen::MatrixXd& via_points, std::vector<int> virtual_rows,
               const BoundaryState& start, const BoundaryState& end, const Limits& limits,
               std::span<const double> durations);

  // Makes the boundary values the method imposes variables too, after the virtual via point
  // coordinates, in physical units (mm/s, mm/s^2, mm/s^3), starting at the values given to
  // setup(): per imposed value (the start's velocity, acceleration, jerk where imposed, then the
  // end's, as Interpolator::boundary_value()), one per axis. For the windowed planner, whose
  // junction states are variables; the problem is then not scalable().
  void free_boundary_values();
  int boundary_variables() const { return boundary_variables_; }

  // Spreads the per-segment work of an evaluation (the exact extrema and the constraints) and
  // of weighted_gradient() (the adjoint's right-hand side) over `executor` from
  // kParallelFromSegments segments on; the band solves stay on the calling thread. Every
  // segment writes only its own results, so the results are the same, bit for bit, with any
  // executor or none (null: serial, the default).
  void set_executor(Executor* executor) { executor_ = executor; }
  static constexpr int kParallelFromSegments = 64;

  int segments() const override { return segments_; }
  int axes() const { return axes_; }
  int variables() const override {
    return segments_ + static_cast<int>(virtual_rows_.size()) * axes_ + boundary_variables_;
  }
  int constraints() const override { return segments_ * axes_ * 6; }
  // Whether multiplying all durations by lambda is an exact time scaling of the job (rest to
  // rest: zero velocity and acceleration at both ends, jerk zero or free).
  bool scalable() const override { return scalable_; }
  double reference_time() const override { return t_ref_; }
  double reference_length() const { return l_ref_; }

  // Variables of the initial guess (all zero) and bounds the optimiser should respect.
  std::vector<double> initial_variables() const;
  double lower_bound(int i) const override;
  double upper_bound(int i) const override;

  // Durations / via points described by x.
  void decode(std::span<const double> x, std::vector<double>& durations,
              Eigen::MatrixXd& via_points) const;
  double total_time(std::span<const double> x) const override;

  // Interpolates at x (one evaluation of the budget) and computes every constraint into g
  // (constraints() values; may be null). After it, the accessors below describe this point.
  // With a Jacobian too: constraints() rows of variables() values, row-major, as NLopt lays it
  // out, exact, from the interpolation's sensitivities: the cost of one evaluation and one more
  // banded solve, where forward differences would cost one evaluation per variable. Where a
  // peak moves from one candidate instant to another the constraint has a kink; the Jacobian
  // is then that of the candidate that is the peak at x.
  using TimingModel::evaluate;
  Status evaluate(std::span<const double> x, double* g, double* jacobian) override;

  // Gradient of sum_i weights[i] g_i at the last successfully evaluated point (variables()
  // values into `gradient`), by one adjoint solve: O(segments), for optimisers of long jobs
  // that need the gradient of one smooth combination of the constraints, not all of them.
  Status weighted_gradient(std::span<const double> weights, std::span<double> gradient) override;
  // The smoothed search's quantity and gradient without a buffer of 18 values per segment: the
  // constraint values are taken again from the peaks the evaluation keeps, so the result is
  // bit for bit that of evaluate() with g and weighted_gradient() with the softmax weights.
  bool fuses_smoothed_gradient() const override { return true; }
  Status evaluate_smoothed(std::span<const double> x, double beta, double& smoothed,
                           std::span<double> gradient) override;

  // Exact factor by which all durations must be multiplied to make the last evaluated point
  // tight (only a true time scaling when scalable()).
  double tight_scale() const override { return tight_scale_; }
  // Largest (peak / limit)^(1/r) on segment k at the last evaluated point.
  double segment_ratio(int k) const override { return segment_ratio_[k]; }
  const Trajectory& trajectory() const { return traj_; }
  const Eigen::MatrixXd& via_points() const { return via_work_; }
  const std::vector<double>& durations() const { return dur_work_; }
  int evaluations() const override { return evaluations_; }

 private:
  // The constraints (and Jacobian rows) of segments [first, last) at the interpolated point.
  void evaluate_segments(int first, int last, double* g, double* jacobian);
  // The adjoint's right-hand side and the direct gradient terms of segments [first, last).
  // weight(gi) is the weight of constraint gi.
  template <class Weight>
  void weigh_segments(int first, int last, const Weight& weight, std::span<double> gradient);
  // The adjoint solve and chain rule after weigh_segments filled adjoint_ and `gradient`.
  template <class Weight>
  Status gradient_of_weighted_sum(const Weight& weight, std::span<double> gradient);
  // Constraint gi's value, as evaluate() writes it, from the kept peak.
  double constraint_value(int gi) const;
  // Runs task(first, last) over contiguous shares of the segments (one share without an
  // executor or below kParallelFromSegments).
  template <class Task>
  void for_segment_shares(Task&& task);

  Executor* executor_ = nullptr;
  Method method_ = Method::k5455;
  int segments_ = 0, axes_ = 0;
  Eigen::MatrixXd via_init_;
  std::vector<int> virtual_rows_;
  BoundaryState start_, end_;
  Limits limits_;
  std::vector<double> dur_init_;
  double t_ref_ = 1.0, l_ref_ = 1.0;
  bool scalable_ = true;
  int boundary_variables_ = 0;
  std::vector<double> d_boundary_;  // sensitivities of the coefficients by boundary values

  Interpolator solver_;
  Trajectory traj_;
  Eigen::MatrixXd via_work_;
  std::vector<double> dur_work_;
  std::vector<double> segment_ratio_;
  std::vector<double> d_log_duration_, d_position_;  // sensitivities of the coefficients
  std::vector<double> peak_value_, peak_tau_;        // per constraint, at the last evaluation
  std::vector<double> adjoint_;
  bool evaluated_ = false;
  double tight_scale_ = 1.0;
  int evaluations_ = 0;
};

// Signed r-th root: keeps the sign, so a peak on the wrong side of zero gives a negative ratio.
double signed_root(double x, int r);

}  // namespace gantry
