#pragma once
// Time-optimal timing (the paper's Eq. 27): choose the segment durations, and the positions of
// any virtual via points, so that the whole move takes the least time while every axis stays
// within its velocity, acceleration and jerk limits at every instant (checked exactly, see
// extrema.hpp). Pure computation: the effort is bounded by an evaluation budget, not by a
// clock, so the same request always gives the same plan; callers time it themselves.

#include <Eigen/Core>
#include <optional>
#include <string_view>
#include <vector>

#include "gantry/executor.hpp"
#include "gantry/interpolation.hpp"
#include "gantry/method.hpp"
#include "gantry/metrics.hpp"
#include "gantry/result.hpp"
#include "gantry/trajectory.hpp"
#include "gantry/vibration.hpp"

namespace gantry {

// Limits of one axis; asymmetric limits allowed (min < 0 < max).
struct AxisLimits {
  double v_min = -225.0, v_max = 225.0;    // [mm/s]
  double a_min = -2400.0, a_max = 2400.0;  // [mm/s^2]
  double j_min = -2400.0, j_max = 2400.0;  // [mm/s^3]
};

struct Limits {
  std::vector<AxisLimits> axes;
  // The same symmetric limits on every axis (the paper's Table 2 is symmetric(3, 225, 2400, 2400)).
  static Limits symmetric(int axes, double v, double a, double j);
};

// Checks the limits themselves (finite, min < 0 < max, one entry per axis).
Status validate_limits(const Limits& limits, int axes);

// The largest windowed budget the job file, gantryd's configuration and gantryctl take (far
// above the evaluations any short job's windowed search spends).
inline constexpr int kMaxWindowedBudget = 1'000'000;

struct PlanOptions {
  int max_evaluations = 20000;          // interpolations the optimiser may spend, restarts included
  int extra_virtual_points = 0;         // virtual via points to insert on request (off by default)
  double feasibility_tolerance = 1e-9;  // relative slack allowed on every limit
  // Local refinement with SLSQP after the segment-equalising first phase, for jobs with at most
  // this many optimisation variables (durations and virtual via point coordinates) and
  // segments: SLSQP's dense subproblem costs about constraints x variables^2 per iterate, and
  // above these sizes the smoothed search below gives nearly the same plan in far less time
  // (the measurements: docs/planning.md, "Long jobs: which search above 23 segments"). 0 turns
  // refinement off.
  int max_refined_variables = 40;
  int max_refined_segments = 23;
  // Larger rest-to-rest jobs instead get L-BFGS on a smoothed scaled total time (gradients by
  // one adjoint solve), limited to this many evaluations: each costs O(via points), so this
  // bounds the planning time of long jobs (docs/planning.md). 0 turns it off.
  int max_large_job_evaluations = 100;
  // SLSQP starts for jobs with virtual via points (their positions make the problem
  // multi-modal): the first from the even split, the others from deterministic perturbations.
  int virtual_point_starts = 8;
  // Rest-to-rest jobs of 2 via points (and of 3, see point_to_point.hpp) are built from the
  // S-curve of every axis (s_curve.hpp) instead of searched for: no search, no solve, within
  // 1 + jerk_ramp of the jerk-limited optimum. false: every job goes to plan_by_search().
  bool point_to_point = true;
  // Width of the jerk ramps of those plans (the S-curve's jerk steps smoothed into linear ramps
  // for 445 / 545 / 5455), as a fraction of the jerk-limited optimum T*: the plan takes at most
  // (1 + jerk_ramp) T*, its jerk ramps last jerk_ramp T* each (snap up to 2 J / that).
  // Within (0, 0.25]; 434 ignores it (its jerk steps anyway and follows the S-curve exactly).
  double jerk_ramp = 0.005;
  // Windowed planning of 5455 and 545 jobs (docs/planning.md, "Windowed planning"): the job is
  // cut at via points into windows of `window_segments` segments (the last one takes the rest),
  // each its own 5455 interpolation (a 545 job's last one a 545), and the state at every
  // junction between two windows is optimised with the durations. kOn forces it wherever the
  // job has room for two windows, kOff keeps the one global interpolation of the paper, kAuto
  // windows where it was measured to give the faster plan.
  enum class Windowing { kOff, kOn, kAuto };
  Windowing windowing = Windowing::kAuto;
  int window_segments = 4;
  // An evaluation budget for the windowed search of the jobs SLSQP refines (those within
  // max_refined_variables / max_refined_segments: the short jobs kAuto plans both ways),
  // counted after the 434 estimate. Every point the search evaluates is scaled to be exactly
  // tight, so wherever it stops its best plan is feasible, only longer than the converged one
  // (pick-and-place 5455: converged after 79, +0.46 % after 20, but random short jobs up to 2x
  // after 20; docs/planning.md, "Short jobs' windowed search"); the plan then says
  // budget_exhausted. 0: until SLSQP converges (the default: no plan longer than today's).
  int max_windowed_refine_evaluations = 0;
  // The windowed mode's estimate (the 434 plan of the same via points) of a job of more than
  // twice this many segments is planned in overlapping chunks of about this many, each reaching
  // past its core by an axis's stopping distance: memory O(chunk) instead of O(job). 0: one
  // 434 plan of the whole job, whatever its length.
  int estimate_chunk_segments = 0;
  // The windowed mode's estimate of a rest-to-rest job of at least this many segments is the
  // look-ahead one instead of the 434 plan (docs/planning.md, "The look-ahead estimate"):
  // durations from the chord lengths, the angles at the via points and the limits, the junction
  // states of a 434 fit at those durations, time O(n) with no search, memory O(chunk). 0: the
  // 434 plan whatever the length.
  int lookahead_estimate_segments = 0;
  // The windowed search of a rest-to-rest job of more than twice this many segments runs chunk
  // by chunk: windows grouped into chunks of about this many segments, the states at the seams
  // between chunks fixed from the estimate (scaled with their segments), each chunk searched
  // alone with its own optimiser storage (memory O(chunk)), on the executor's threads, the
  // whole plan then scaled to be exactly tight (docs/planning.md, "The search in chunks"). 0:
  // one search over the whole job.
  int search_chunk_segments = 0;
  // Runs the windows of long jobs on several threads (null: the calling thread only). The plan
  // is the same whatever the executor (docs/planning.md).
  Executor* executor = nullptr;
  // false: a windowed plan keeps only its timing (durations, window bounds and junction states:
  // a few numbers per via point) and leaves Plan::trajectory empty; every window is still built
  // and checked exactly, its metrics merged, and then dropped. A consumer builds the windows
  // again as it needs them (build_window), in memory that does not grow with the job. Plans
  // that are one interpolation (global, point-to-point) are laid out whatever this says. A
  // cyclic plan keeps each kind of cycle (first, middle, last) laid out once instead of R cycles
  // one after another (Plan::cycle_kinds): memory does not grow with the repetitions.
  bool lay_out = true;
  // Vibration-aware timing (docs/vibration.md): structural modes whose residual after the
  // motion must stay within `residual_tolerance` [mm]. Empty: the time-optimal plan. Given: the
  // job (one cycle, ending at rest) is planned as the search plans it and retimed (a windowed
  // plan in its last windows, a global one as a whole) for the least total time that meets the
  // tolerance within the same limits. A robust mode's sensitivity (ModeResidual) must also stay
  // within `sensitivity_tolerance` [mm]: to first order, the residual a 10 % frequency error adds.
  std::vector<VibrationMode> suppress_modes;
  double residual_tolerance = 1e-3;
  double sensitivity_tolerance = 3e-3;
};

struct PlanRequest {
  Method method = Method::k5455;
  Eigen::MatrixXd via_points;  // one row per via point, one column per axis [mm]
  BoundaryState start;         // as for interpolation; empty = rest
  BoundaryState end;
  Limits limits;
  PlanOptions options;
  // Cyclic jobs: the via-point cycle is run `repetitions` times; every cycle boundary passes
  // with jerk `cycle_jerk` (one value per axis; empty = 0), the very start and end with zero jerk.
  int repetitions = 1;
  std::vector<double> cycle_jerk;
  // Velocity and acceleration at every cycle boundary (one value per axis; empty = 0). The
  // default passes the cycle's first via point at rest in v and a, with jerk `cycle_jerk`.
  std::vector<double> cycle_velocity;
  std::vector<double> cycle_acceleration;
};

// Which planner made a plan.
enum class PlanSource {
  kSearch,        // the optimiser (plan_by_search)
  kPointToPoint,  // the S-curve construction of a 2-point move (or a 3-point one through a
                  // middle point on the chord)
  kStopAndGo,     // a 3-point move built as two S-curve moves with a stop at the middle point,
                  // chosen because it was faster than the search's plan
};
const char* to_string(PlanSource source);  // "search", "point_to_point", "stop_and_go"

struct Plan {
  Method method = Method::k5455;
  // The whole move (all cycles of a cyclic job, one after another); empty for a windowed or a
  // cyclic plan made with options.lay_out = false (laid_out() says which).
  Trajectory trajectory;
  Eigen::MatrixXd via_points;     // the via points of the trajectory, virtual ones included
  std::vector<double> durations;  // one per segment of `trajectory`
  std::vector<int> virtual_rows;  // rows of `via_points` that are virtual
  int virtual_points = 0;         // how many virtual via points were inserted (per cycle)
  int evaluations = 0;            // interpolations spent
  bool budget_exhausted = false;  // true: the budget ran out; this is the best feasible plan found
  Metrics metrics;
  int cycles = 1;                        // repetitions of the via-point cycle
  std::vector<int> cycle_first_segment;  // index of the first segment of every cycle (laid out)
  // A cyclic plan made with options.lay_out = false: the kinds of cycle, each laid out once and
  // checked on its own (first, middle, last; first and last for 2 cycles), and `trajectory`
  // empty. Cycle c runs cycle_kinds[cycle_kind(c)] from time cycle_start(c); the kinds meet in
  // the same state, so the cycles one after another are the laid-out plan. via_points,
  // durations and virtual_rows are then those of one cycle (the first); cycle_first_segment is
  // empty. Walk it with cycle_at() (gantry/cycle_walk.hpp).
  std::vector<Trajectory> cycle_kinds;
  PlanSource source = PlanSource::kSearch;
  // Rest-to-rest jobs of 2 via points planned with options.point_to_point (and 3-point ones
  // through a middle point on the chord): the jerk-limited optimum (the slowest axis's S-curve,
  // what Ruckig returns) [s], so that the price of continuous jerk is
  // metrics.duration / jerk_limited_optimum. 0 for any other job.
  double jerk_limited_optimum = 0.0;
  // Windowed plans (per cycle of a cyclic job): the interpolations the trajectory is made of.
  // One global interpolation: windows = 1 and the vectors below are empty. Otherwise segment
  // window_first_segment[w] starts window w (windows + 1 values, the last = segments of the
  // cycle), and window_states[w] is the state at that window's first via point (windows + 1
  // states, the first the start, the last the end): every window can be rebuilt on its own from
  // the via points, its durations and its two states (build_window).
  int windows = 1;
  std::vector<int> window_first_segment;
  std::vector<BoundaryState> window_states;

  bool laid_out() const { return trajectory.segments() > 0; }
  bool compact_cycles() const { return !cycle_kinds.empty(); }
  // Plans with options.suppress_modes: the predicted residual of every mode on every axis it
  // acts on, and the total time of the time-optimal plan before the retiming (0 when it needed
  // none), so that the price of the suppression is metrics.duration / time_optimal_duration.
  std::vector<ModeResidual> residuals;
  double time_optimal_duration = 0.0;
};

// Plans the time-optimal trajectory, or says exactly which constraint cannot be met: rest-to-rest
// moves of 2 or 3 via points through plan_point_to_point() (point_to_point.hpp) unless
// options.point_to_point is false, every other job through plan_by_search().
Result<Plan> plan_time_optimal(const PlanRequest& request);

// The optimiser alone, for any job (docs/planning.md, "The algorithm").
Result<Plan> plan_by_search(const PlanRequest& request);
// "on" / "off" / "auto" as in job files and on the command line.
std::optional<PlanOptions::Windowing> parse_windowing(std::string_view text);

// "windowed" or "global": which kind of interpolation a plan is.
const char* planning_mode(const Plan& plan);

// Rebuilds window w (of the first cycle) of a windowed plan into `out`, as the planner built it:
// the same via points, durations and boundary states, hence the same coefficients. For a
// consumer that lays the trajectory out window by window.
Status build_window(const Plan& plan, int w, Interpolator& solver, Trajectory& out);

// The metrics of a move made of `first`, then `then` (durations and integrals add up, peaks
// are the largest).
Metrics merge_metrics(const Metrics& first, const Metrics& then);

// Whether every peak of `traj` is within `limits` (relative tolerance); on failure the message
// names the axis, the quantity, the peak, the limit and the time of the peak.
Status check_limits(const Trajectory& traj, const Limits& limits, double relative_tolerance = 1e-9);

}  // namespace gantry
