#pragma once
// The homing procedure a CiA 402 drive runs by itself in homing mode (6), for gantry-sim: the
// methods a gantry uses, the switches and index pulse it looks for, and the motion (a velocity
// ramped at the homing acceleration 0x609A to the homing speeds 0x6099:1 / :2). Positions are the
// axis's own, in mm, in the coordinate it had at power on; the drive redefines its position from
// home_mm() afterwards. Pure numerics: the drive calls step() every sub-step.
//
// Methods (CiA 402-2, homing methods):
//   1 / 2     negative / positive limit switch, then the next index pulse
//   3 / 4     positive home switch (active above it), edge approached moving negative / positive,
//             then the next index pulse
//   5 / 6     negative home switch (active below it), approached moving positive / negative, index
//   17 / 18   negative / positive limit switch edge (1 / 2 without the index pulse)
//   19 / 20   3 / 4 without the index pulse
//   21 / 22   5 / 6 without the index pulse
//   33 / 34   the next index pulse moving negative / positive
//   35, 37    the current position
// A limit switch met while looking for anything else ends the search with a homing error (no
// switch or pulse within the travel), as does a limit method whose switch is absent.

#include <cstdint>

namespace gantry::sim {

// Where the axis's sensors sit, in its power-on coordinate (mm).
struct HomingSensors {
  double negative_limit_mm = -1000.0;  // the negative limit switch is active at and below this
  double positive_limit_mm = 1000.0;   // the positive one at and above this
  double home_switch_mm = 0.0;         // the home switch's edge
  double index_pitch_mm = 5.0;         // one index pulse per motor turn; <= 0: no index pulse
  double index_phase_mm = 0.0;         // an index pulse sits at phase + k x pitch
};

struct HomingSpeeds {
  double to_switch_mm_s = 20.0;       // 0x6099:1
  double to_zero_mm_s = 2.0;          // 0x6099:2
  double acceleration_mm_s2 = 200.0;  // 0x609A
};

bool homing_method_supported(int method);

enum class HomingStatus : std::uint8_t {
  kNotStarted,  // in mode 6, bit 4 not raised yet (or raised again after an end)
  kInProgress,
  kInterrupted,  // bit 4 fell, halt, or the mode changed: stopping, then at rest
  kAttained,     // home found (home_mm() valid); stopping, then at rest
  kError,        // no switch / pulse found within the travel; stopping, then at rest
};

class HomingMotion {
 public:
  // Starts `method` from `position_mm`, the axis at rest there (demand = position).
  void start(int method, const HomingSpeeds& speeds, const HomingSensors& sensors,
             double position_mm);
  void interrupt();
  // Mode 6 entered: not started, at rest.
  void reset() {
    status_ = HomingStatus::kNotStarted;
    phase_ = Phase::kStop;
    velocity_ = target_velocity_ = 0.0;
  }
  // One sub-step of dt s: `actual_mm` is where the axis is (its sensors see it). Returns the
  // position demand for the step.
  double step(double actual_mm, double dt);

  HomingStatus status() const { return status_; }
  bool at_rest() const { return velocity_ == 0.0 && target_velocity_ == 0.0; }
  double home_mm() const { return home_mm_; }
  double demand() const { return demand_; }
  double velocity() const { return velocity_; }

 private:
  enum class Phase : std::uint8_t { kSeek, kBackOff, kApproach, kIndex, kStop };
  bool sensor(double x) const;  // the method's switch, active?
  void finish(HomingStatus status);

  int method_ = 35;
  HomingSpeeds speeds_;
  HomingSensors sensors_;
  HomingStatus status_ = HomingStatus::kNotStarted;
  Phase phase_ = Phase::kStop;
  int sensor_kind_ = 0;       // 0 none, 1 negative limit, 2 positive limit, 3 / 4 home switch +/-
  bool start_state_ = false;  // the sensor's state on the side the final approach starts from
  int final_dir_ = 1;         // direction of the final approach
  bool use_index_ = false;
  double demand_ = 0.0;
  double velocity_ = 0.0;
  double target_velocity_ = 0.0;
  double last_actual_ = 0.0;
  double home_mm_ = 0.0;
};

}  // namespace gantry::sim
