#include "gantry/sim/homing.hpp"

#include <algorithm>
#include <cmath>

namespace gantry::sim {

bool homing_method_supported(int m) {
  return (m >= 1 && m <= 6) || (m >= 17 && m <= 22) || m == 33 || m == 34 || m == 35 || m == 37;
}

void HomingMotion::start(int method, const HomingSpeeds& speeds, const HomingSensors& sensors,
                         double position_mm) {
  method_ = method;
  speeds_ = speeds;
  sensors_ = sensors;
  demand_ = last_actual_ = position_mm;
  velocity_ = target_velocity_ = 0.0;
  status_ = HomingStatus::kInProgress;
  const int base = method > 16 && method <= 30 ? method - 16 : method;  // 17.. = 1.. less index
  use_index_ = method <= 14;
  switch (base) {
    case 1:  // negative limit switch: from behind it (active), moving positive
      sensor_kind_ = 1, start_state_ = true, final_dir_ = 1;
      break;
    case 2:
      sensor_kind_ = 2, start_state_ = true, final_dir_ = -1;
      break;
    case 3:  // positive home switch, falling edge moving negative: start where it is active
      sensor_kind_ = 3, start_state_ = true, final_dir_ = -1;
      break;
    case 4:
      sensor_kind_ = 3, start_state_ = false, final_dir_ = 1;
      break;
    case 5:  // negative home switch (active below its edge), left moving positive
      sensor_kind_ = 4, start_state_ = true, final_dir_ = 1;
      break;
    case 6:
      sensor_kind_ = 4, start_state_ = false, final_dir_ = -1;
      break;
    default:
      sensor_kind_ = 0;
      break;
  }
  if (method == 35 || method == 37) {
    home_mm_ = position_mm;
    finish(HomingStatus::kAttained);
    return;
  }
  if (method == 33 || method == 34) {
    final_dir_ = method == 33 ? -1 : 1;
    use_index_ = true;
    phase_ = Phase::kIndex;
    target_velocity_ = final_dir_ * speeds_.to_zero_mm_s;
    return;
  }
  if (!homing_method_supported(method)) {
    finish(HomingStatus::kError);
    return;
  }
  if (sensor(position_mm) == start_state_) {
    // Already on the side the final approach starts from. For a limit switch that means standing
    // on it: approach at once. A home switch is first found at speed, away from the start side.
    if (sensor_kind_ <= 2) {
      phase_ = Phase::kApproach;
      target_velocity_ = final_dir_ * speeds_.to_zero_mm_s;
    } else {
      phase_ = Phase::kSeek;
      target_velocity_ = final_dir_ * speeds_.to_switch_mm_s;
    }
  } else {
    phase_ = Phase::kBackOff;
    target_velocity_ = -final_dir_ * speeds_.to_switch_mm_s;
  }
}

bool HomingMotion::sensor(double x) const {
  switch (sensor_kind_) {
    case 1:
      return x <= sensors_.negative_limit_mm;
    case 2:
      return x >= sensors_.positive_limit_mm;
    case 3:
      return x >= sensors_.home_switch_mm;
    case 4:
      return x <= sensors_.home_switch_mm;
    default:
      return false;
  }
}

void HomingMotion::interrupt() {
  if (status_ != HomingStatus::kInProgress) return;
  finish(HomingStatus::kInterrupted);
}

void HomingMotion::finish(HomingStatus status) {
  status_ = status;
  phase_ = Phase::kStop;
  target_velocity_ = 0.0;
}

double HomingMotion::step(double actual_mm, double dt) {
  const double prev = last_actual_;
  last_actual_ = actual_mm;
  if (status_ == HomingStatus::kInProgress) {
    const bool on_negative_limit = actual_mm <= sensors_.negative_limit_mm;
    const bool on_positive_limit = actual_mm >= sensors_.positive_limit_mm;
    const bool own_limit = (sensor_kind_ == 1 && on_negative_limit && !on_positive_limit) ||
                           (sensor_kind_ == 2 && on_positive_limit && !on_negative_limit);
    const bool moving_into_limit =
        (on_negative_limit && target_velocity_ < 0) || (on_positive_limit && target_velocity_ > 0);
    if (moving_into_limit && !own_limit) {
      finish(HomingStatus::kError);  // the end of the travel, and nothing found
    } else if (moving_into_limit && own_limit && phase_ != Phase::kBackOff) {
      finish(HomingStatus::kError);  // searching for the index pulse on the limit
    }
  }
  if (status_ == HomingStatus::kInProgress) {
    const bool s = sensor(actual_mm);
    switch (phase_) {
      case Phase::kSeek:
        if (s != start_state_) {
          phase_ = Phase::kBackOff;
          target_velocity_ = -final_dir_ * speeds_.to_switch_mm_s;
        }
        break;
      case Phase::kBackOff:
        if (s == start_state_) {
          phase_ = Phase::kApproach;
          target_velocity_ = final_dir_ * speeds_.to_zero_mm_s;
        }
        break;
      case Phase::kApproach:
        // The edge counts while moving the final way (the back-off's deceleration may still
        // cross it the other way).
        if (s != start_state_ && velocity_ * final_dir_ > 0) {
          if (use_index_) {
            phase_ = Phase::kIndex;
          } else {
            home_mm_ = actual_mm;
            finish(HomingStatus::kAttained);
          }
        }
        break;
      case Phase::kIndex:
        if (sensors_.index_pitch_mm > 0 && velocity_ * final_dir_ > 0) {
          // A pulse between the last sub-step's position and this one, in the direction moved.
          const double p = sensors_.index_pitch_mm;
          const double k_prev = std::floor((prev - sensors_.index_phase_mm) / p);
          const double k_now = std::floor((actual_mm - sensors_.index_phase_mm) / p);
          if (k_now != k_prev) {
            home_mm_ = sensors_.index_phase_mm + std::max(k_now, k_prev) * p;
            finish(HomingStatus::kAttained);
          }
        }
        break;
      case Phase::kStop:
        break;
    }
  }
  // The velocity follows its target at the homing acceleration; the demand integrates it.
  const double dv = speeds_.acceleration_mm_s2 * dt;
  if (velocity_ < target_velocity_) {
    velocity_ = std::min(velocity_ + dv, target_velocity_);
  } else if (velocity_ > target_velocity_) {
    velocity_ = std::max(velocity_ - dv, target_velocity_);
  }
  demand_ += velocity_ * dt;
  return demand_;
}

}  // namespace gantry::sim
