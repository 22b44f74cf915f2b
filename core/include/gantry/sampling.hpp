#pragma once
// Sampling a trajectory at the cycle period: the grid t_i = i * period, plus one last sample at
// exactly the end time when the end does not fall on the grid, so the final position is always
// commanded exactly.

#include <cstddef>
#include <span>

#include "gantry/trajectory.hpp"

namespace gantry {

// Number of samples, including t = 0 and the end.
std::size_t sample_count(double duration, double period);
// Time of sample i (the last one is exactly `duration`).
double sample_time(std::size_t i, double duration, double period);

// Values per sample row: t, then p, v, a, j for every axis.
inline std::size_t sample_stride(int axes) { return 1 + 4 * static_cast<std::size_t>(axes); }

// Writes samples first, first+1, ... into `rows` (row-major, sample_stride values per row) until
// the buffer or the trajectory ends; returns the number of rows written. Never allocates, so the
// caller can fill a fixed buffer chunk by chunk.
std::size_t sample(const Trajectory& traj, double period, std::size_t first,
                   std::span<double> rows);

}  // namespace gantry
