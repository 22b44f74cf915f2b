#pragma once
// The O(n) estimate a long windowed job starts from (internal to core/src/planning;
// docs/planning.md, "The look-ahead estimate"): per-segment durations from the geometry and the
// limits alone, as a CNC look-ahead finds its feed rates, then the junction states of a 434
// interpolation at those durations, fitted chunk by chunk. No search: time O(n), memory
// O(chunk) beyond the result, the same result with any executor.

#include <Eigen/Core>
#include <span>
#include <vector>

#include "chunked_estimate.hpp"
#include "gantry/planner.hpp"

namespace gantry::planning {

// Durations of every segment of a rest-to-rest job through `via`: the speed at every via point
// is bounded by the segments' own velocity limits and by the acceleration and jerk that turning
// there needs (the chord angles and lengths); a backward then a forward pass with the path's
// acceleration and jerk limits carries the rest ends and the slow corners to their neighbours;
// each segment takes the slower of the two passes' times over its chord. Only the shape matters
// to the windowed search (it scales every point it evaluates to exact tightness).
std::vector<double> lookahead_durations(const Eigen::MatrixXd& via, const Limits& limits);

// The 434 interpolation's state (v, a and the mean of the two jerks, as state_at_knot) at every
// window bound of `bounds` at the given durations, from chunks of about `chunk_segments`
// segments whose cores start and end at window bounds, each reaching `overlap` segments past
// its core on both sides and interpolated from rest to rest there (the job's own ends keep
// `start` and `end`, without jerk). The cubic chain's influence decays by about 0.27 per
// segment, so a chunk's own ends move the states of its core by about 0.27^overlap of their
// size: 20 segments put a seam within 1e-11 of one interpolation of the whole job. One entry
// per bound; the job's own ends are left empty. `interpolated` receives the segments
// interpolated in all (overlaps included).
Result<std::vector<BoundaryState>> chunked_fit_states(
    const Eigen::MatrixXd& via, std::span<const double> durations, const BoundaryState& start,
    const BoundaryState& end, const std::vector<int>& bounds, int chunk_segments, int overlap,
    long long* interpolated = nullptr);

inline constexpr int kFitChunkSegments = 256;
inline constexpr int kFitOverlap = 20;

// Whether the windowed estimate of a job of `segments` is the look-ahead one
// (PlanOptions::lookahead_estimate_segments).
bool lookahead_estimates(int segments, const PlanOptions& options);

// The look-ahead durations and the chunked fit's states at `bounds`; `evaluations` counts the
// fit as whole-job interpolations (rounded up).
Result<WindowedEstimate> lookahead_estimate(const Eigen::MatrixXd& via, const BoundaryState& start,
                                            const BoundaryState& end, const Limits& limits,
                                            const std::vector<int>& bounds);

}  // namespace gantry::planning
