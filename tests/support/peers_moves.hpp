#pragma once
// The four rest-to-rest moves PEERS.md gives Ruckig's durations for (v 225 mm/s, a 2400 mm/s^2,
// j 2400 mm/s^3 on every axis, from the origin, time synchronisation): the jerk-limited optima
// the point-to-point tests and benchmarks compare with.

namespace gantry::bench {

struct PeersMove {
  double x, y, z;
  double ruckig_duration;  // [s], six decimals as published
};

inline constexpr PeersMove kPeersMoves[4] = {{300, 200, 100, 1.945706},
                                             {50, 0, 0, 0.873580},
                                             {500, 0, 0, 2.834595},
                                             {100, 100, 100, 1.100642}};

}  // namespace gantry::bench
