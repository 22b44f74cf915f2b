#pragma once
// The timing problem of a job cut into windows at via points (internal to core/src/planning):
// every window is a 5455 interpolation (the last one a 545 for a 545 job, whose end jerk is
// free) from the state at its first via point to the state at its last, and the state (v, a, j
// of every axis) at every junction between two windows is a variable, shared by both windows,
// so p, v, a and j are continuous across it. Given the junction states the windows are
// independent: an evaluation interpolates them one by one (in parallel with an executor), and
// the gradient of a weighted sum of the constraints is one adjoint solve per window. The
// windows share one interpolation workspace per thread and keep only their results between
// evaluations; the smoothed search's gradient is taken inside each window's evaluation
// (evaluate_smoothed). Cost and memory are O(segments).
//
// Variables: x_k = log(T_k / T_ref) for every segment, then for every inner junction j, order
// r = 1..3 and axis a the scaled state u, with
//     state = u * s_(r,a) * (tau0_j / tau_j)^r,    tau_j = sqrt(T_(left of j) T_(right of j)),
// s the limit of that axis and order and tau0_j the value of tau_j at setup. Multiplying every
// duration by lambda multiplies tau_j by lambda and the state by lambda^-r, so a common shift
// of the log-durations is an exact time scaling (scalable() for a rest-to-rest job) although
// the junctions are not at rest, and u stays of order one.
//
// Constraints: those of every window's TimingProblem, in segment order, so the layout is that of
// one TimingProblem of the whole job. One evaluate() counts as one evaluation of the budget:
// it costs about as much as one interpolation of the whole job.

#include <Eigen/Core>
#include <span>
#include <vector>

#include "gantry/executor.hpp"
#include "gantry/interpolation.hpp"
#include "gantry/planner.hpp"
#include "gantry/timing.hpp"

namespace gantry::planning {

class WindowedProblem final : public TimingModel {
 public:
  // `bounds`: the first via point of every window, then the last via point (windows() + 1
  // values, bounds[0] = 0). `junctions[j]`: the initial state at via point bounds[j] (entries
  // 0 and windows() are ignored: the job's own start and end apply there). `durations`: the
  // initial guess; it fixes T_ref and tau0. The executor may be null (serial).
  Status setup(Method method, const Eigen::MatrixXd& via_points, std::vector<int> bounds,
               const BoundaryState& start, const BoundaryState& end, const Limits& limits,
               std::span<const double> durations, std::span<const BoundaryState> junctions,
               Executor* executor);

  // Makes the job's start (end) state follow the problem's pace: state = given / G^r, G the
  // geometric mean of T / T0 over all segments (T0 the durations at setup). A chunk of a
  // longer job (its ends are seams between chunks) is then scalable like a rest-to-rest job,
  // its ends move with it under a time scaling, and two chunks' views of one seam differ by
  // their paces alone (docs/planning.md, "The search in
  // chunks").
  void follow_ends(bool start, bool end);

  int windows() const { return static_cast<int>(bounds_.size()) - 1; }
  int segments() const override { return segments_; }
  int variables() const override { return segments_ + 3 * axes_ * (windows() - 1); }
  int constraints() const override { return segments_ * axes_ * 6; }
  bool scalable() const override { return scalable_; }
  double reference_time() const override { return t_ref_; }
  double lower_bound(int i) const override;
  double upper_bound(int i) const override;
  double total_time(std::span<const double> x) const override;

  std::vector<double> initial_variables() const;

  using TimingModel::evaluate;
  Status evaluate(std::span<const double> x, double* g, double* jacobian) override;
  // Re-interpolates every window at the last evaluated point (no evaluation counted): the
  // windows keep no factorisation between calls. The smoothed search uses the fused
  // evaluate_smoothed() instead; this is for callers that weight the constraints themselves.
  Status weighted_gradient(std::span<const double> weights, std::span<double> gradient) override;
  bool fuses_smoothed_gradient() const override { return true; }
  Status evaluate_smoothed(std::span<const double> x, double beta, double& smoothed,
                           std::span<double> gradient) override;
  double tight_scale() const override { return tight_scale_; }
  double segment_ratio(int k) const override { return segment_ratio_[k]; }
  int evaluations() const override { return evaluations_; }

  // Durations and the state at every window boundary (windows() + 1 entries: the job's start,
  // the junctions, the job's end) described by x.
  void decode(std::span<const double> x, std::vector<double>& durations,
              std::vector<BoundaryState>& states) const;
  const std::vector<int>& bounds() const { return bounds_; }
  // The method of window w's interpolation.
  Method window_method(int w) const;

 private:
  // Window w's local variables (its log-durations relative to its own reference time, then its
  // boundary values) from x.
  void local_variables(std::span<const double> x, int w, std::vector<double>& local) const;
  // Junction j's state of order r on axis a at x, u * factor, and where u sits in x.
  double junction_state(std::span<const double> x, int j, int r, int a) const;
  double state_factor(std::span<const double> x, int j, int r, int a) const;
  std::size_t state_index(int j, int r, int a) const;
  double state_scale(int r, int a) const;
  // The job's start (side 0) or end (side 1) state of order r at x, and its factor (T0 / T)^r
  // (1 unless follow_ends() made it follow the pace).
  double end_state(std::span<const double> x, int side, int r, int a) const;
  double end_factor(std::span<const double> x, int side, int r) const;
  // How one of window w's boundary values at an inner junction depends on x at a point: its
  // index among the window's local variables, its order, where its u sits in x, the junction's
  // via point, u itself and state_factor(). A job's end that follows the pace: `segment` is 0
  // (-1 for a junction), x_u the given state and factor end_factor(); it has no u, and its
  // derivative is spread over every segment.
  struct ChainTerm {
    int local, order;
    std::size_t u;
    int junction;
    double x_u, factor;
    int segment = -1;
  };
  void chain_terms(std::span<const double> x, int w, std::vector<ChainTerm>& terms) const;
  // Adds one row of derivatives by window w's local variables, carried to x (described by
  // chain_terms at x), to `out`.
  void add_chain(int w, std::span<const ChainTerm> terms, const double* local, double* out) const;

  Method method_ = Method::k5455;
  int segments_ = 0, axes_ = 0;
  std::vector<int> bounds_;
  BoundaryState start_, end_;
  Limits limits_;
  double t_ref_ = 1.0;
  bool scalable_ = true;
  bool follow_start_ = false, follow_end_ = false;
  Executor* executor_ = nullptr;
  std::vector<double> durations0_;  // the initial guess
  std::vector<double> tau0_;        // per window boundary (inner ones used)
  std::vector<double> u0_;          // initial scaled junction states
  std::vector<double> log_ref_;     // per window: log(T_ref / window's reference time)

  // One interpolation workspace per thread serves all windows of its share (windows keep
  // nothing between evaluations but their results below): memory O(segments) with a small
  // constant, and the workspace stays in cache.
  struct Workspace {
    TimingProblem problem;
    std::vector<double> x, g, jacobian, weights, gradient;
    BoundaryState start, end;
    std::vector<ChainTerm> chain;
  };
  // Sets `ws` up for window w (its via points, initial durations and the shape of its
  // boundary values; the values themselves are variables).
  Status prepare(Workspace& ws, int w) const;
  Status evaluate_window(Workspace& ws, int w, std::span<const double> x, double* g, bool jacobian);
  // The job's tight scale from the windows' (or the refusal of the first that failed).
  Status finish_evaluation(std::span<const double> x, double* g, double* jacobian);
  // Runs task(workspace, w) for every window, in contiguous shares, one workspace per share.
  template <class Task>
  void for_each_window(Task&& task);

  Eigen::MatrixXd via_;
  BoundaryState zero_;  // v, a and j zero on every axis: a junction's shape
  std::vector<Workspace> work_;
  std::vector<std::size_t> local_first_;  // per window: where its local gradient starts
  std::vector<double> local_gradient_;    // per window: d (its weighted sum) / d local x
  std::vector<double> window_scale_;      // per window: its tight scale
  std::vector<double> window_sum_;        // per window: sum of exp(beta (g + 1 - scale))
  std::vector<double> segment_ratio_;     // per segment, at the last evaluation
  std::vector<Status> window_status_;
  std::vector<double> chain_;     // one window's scaled local gradient
  std::vector<ChainTerm> terms_;  // its chain terms (calling thread)
  double tight_scale_ = 1.0;
  int evaluations_ = 0;
  bool evaluated_ = false;
  std::vector<double> last_x_;  // the point of the last successful evaluate()
};

}  // namespace gantry::planning
