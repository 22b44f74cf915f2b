#pragma once
// The estimate a long windowed job starts from, planned in overlapping chunks (internal to
// core/src/planning; docs/planning.md, "Windowed planning", "The estimate of long jobs").

#include <Eigen/Core>
#include <vector>

#include "gantry/planner.hpp"

namespace gantry::planning {

// Durations of every segment and the state at every window bound of a windowed job, with the
// evaluations they cost counted as whole-job interpolations.
struct WindowedEstimate {
  std::vector<double> durations;
  std::vector<BoundaryState> states;  // one per bound; the job's own ends are left empty
  int evaluations = 0;
};

// Without jerk: what a 434 plan of the same via points can be given.
BoundaryState without_jerk(const BoundaryState& s);

// The state of `traj` at knot i: v and a (continuous there), and the mean of the jerks either
// side (434's jerk jumps at via points; both windows then start from the same value).
BoundaryState state_at_knot(const Trajectory& traj, int i);

// Whether the estimate of a windowed job of `segments` is planned in chunks
// (PlanOptions::estimate_chunk_segments).
bool chunks_estimate(int segments, const PlanOptions& options);

// The 434 plan of `via`, cut into chunks of about options.estimate_chunk_segments segments whose
// cores start and end at window bounds; each chunk is planned from rest to rest (the job's own
// ends keep their states, without jerk) with `share` evaluations, and reaches past its core on
// each side by the path an axis needs to stop from its velocity limit (at least
// kLeastChunkOverlap segments), so that its rest ends do not slow its core. Each core keeps its
// chunk's durations and, at every window bound inside it, the chunk's velocity, acceleration
// and the mean of the two jerks. Time O(n), memory O(chunk) beyond the result; the chunks are
// planned one after the other (each on options.executor), so the estimate is the same with
// any executor.
Result<WindowedEstimate> chunked_estimate(const Eigen::MatrixXd& via, const BoundaryState& start,
                                          const BoundaryState& end, const Limits& limits,
                                          const PlanOptions& options, int share,
                                          const std::vector<int>& bounds);

// The segments a chunk reaches past a core boundary at via point `knot`: from there towards
// `direction` (+1 or -1), until the chord lengths add up to the stopping distance, at least
// kLeastChunkOverlap, at most to the job's end.
int chunk_overlap(const Eigen::MatrixXd& via, const Limits& limits, int knot, int direction);

inline constexpr int kLeastChunkOverlap = 8;

// The distance the slowest-stopping axis needs to stop from its velocity limit with its
// acceleration and jerk limits (the S-curve's braking distance).
double longest_stopping_distance(const Limits& limits);

}  // namespace gantry::planning
