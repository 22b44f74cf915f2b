#pragma once
// The windowed planning mode (internal to core/src/planning; docs/planning.md, "Windowed
// planning"): a 5455 or 545 job cut at via points into windows, each a 5455 interpolation
// between two junction states, the states optimised with the durations.

#include <Eigen/Core>
#include <span>
#include <vector>

#include "gantry/planner.hpp"
#include "plan_job.hpp"

namespace gantry::planning {

struct WindowedJob {
  JobPlan job;  // the whole trajectory, windows laid out one after another (none without lay_out)
  std::vector<int> bounds;            // first segment of every window, then the segment count
  std::vector<BoundaryState> states;  // the state at every bound
  Metrics metrics;                    // of the windows, merged (options.lay_out false only)
  double duration = 0.0;              // the sum of the durations
};

// Windows of `window_segments` segments over `segments` (the last takes the rest, at least what
// its method needs); empty when the job has no room for two windows.
std::vector<int> window_bounds(Method method, int segments, int window_segments);

// Where kAuto windows a job: 5455 and 545 jobs, rest to rest, with room for two windows
// (docs/planning.md gives the measurements behind it).
bool windowing_pays(Method method, int segments, const BoundaryState& start,
                    const BoundaryState& end, const PlanOptions& options);

// The method of window w of `windows` in a job of `method`: 5455, but a 545 job's last window
// is a 545 (its end jerk is free).
Method window_method(Method method, int w, int windows);

// Builds window w of a windowed timing (its via points, durations and the states at its two
// bounds) into `out`: the one place that says how a window is interpolated.
Status build_window(Method method, const Eigen::MatrixXd& via, std::span<const double> durations,
                    const std::vector<int>& bounds, const std::vector<BoundaryState>& states, int w,
                    Interpolator& solver, Trajectory& out);

// Builds every window of a windowed timing and checks it against `limits` (relative
// `tolerance`): laid out one after another into `whole` when `lay_out`, else measured into
// `metrics` and dropped. The refusal of the first window that fails.
Status build_windows(Method method, const Eigen::MatrixXd& via, std::span<const double> durations,
                     const std::vector<int>& bounds, const std::vector<BoundaryState>& states,
                     const Limits& limits, double tolerance, bool lay_out, Trajectory& whole,
                     Metrics& metrics);

// Why a job cannot be windowed when windowing is forced (PlanOptions::Windowing::kOn).
Status check_windowing(const PlanRequest& request, int segments, std::size_t virtual_points);

// Plans the job windowed within `budget` evaluations (one evaluation interpolates every
// window once), or says why not.
Result<WindowedJob> plan_windowed(Method method, const Eigen::MatrixXd& via,
                                  const BoundaryState& start, const BoundaryState& end,
                                  const Limits& limits, const PlanOptions& options, int budget);
// The same search from a given plan of the same via points (its durations, and its state at
// every junction) instead of the 434 estimate. Measured for kAuto's short jobs from their
// global plan (`planner_bench --short-jobs`, docs/planning.md) and not taken: better on average,
// but up to 2.2x slower plans where the global plan is a poor start.
Result<WindowedJob> plan_windowed(Method method, const Eigen::MatrixXd& via,
                                  const BoundaryState& start, const BoundaryState& end,
                                  const Limits& limits, const PlanOptions& options, int budget,
                                  const JobPlan& estimate);
// Whether the windowed search of a job of `segments` segments runs chunk by chunk
// (PlanOptions::search_chunk_segments; rest-to-rest jobs only).
bool searches_in_chunks(int segments, const BoundaryState& start, const BoundaryState& end,
                        const PlanOptions& options);
// Whether the windowed search of such a job is SLSQP (within max_refined_segments and
// max_refined_variables, the junction states counted), not the smoothed search.
bool windowed_search_refines(Method method, int segments, int axes, const PlanOptions& options);

}  // namespace gantry::planning
