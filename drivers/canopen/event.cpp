#include "gantry/canopen/event.hpp"

namespace gantry::canopen {

const char* to_string(EventKind kind) {
  switch (kind) {
    case EventKind::kHeartbeatBootTimeout:
      return "heartbeat boot timeout";
    case EventKind::kHeartbeatLost:
      return "heartbeat lost";
    case EventKind::kHeartbeatRecovered:
      return "heartbeat recovered";
    case EventKind::kNodeRebooted:
      return "node rebooted";
    case EventKind::kNmtStateChanged:
      return "NMT state changed";
    case EventKind::kEmcy:
      return "EMCY";
    case EventKind::kEmcyCleared:
      return "EMCY cleared";
    case EventKind::kTpdoSilence:
      return "TPDO silence";
    case EventKind::kTpdoRecovered:
      return "TPDO recovered";
    case EventKind::kDriveFault:
      return "drive fault";
    case EventKind::kFollowingError:
      return "following error";
    case EventKind::kStateMachineFailed:
      return "CiA 402 request failed";
    case EventKind::kStateMachineDone:
      return "CiA 402 request done";
    case EventKind::kBootDone:
      return "boot done";
    case EventKind::kBootFailed:
      return "boot failed";
    case EventKind::kSyncMissed:
      return "SYNC periods missed";
    case EventKind::kTargetRejected:
      return "target rejected";
    case EventKind::kLeftOperationEnabled:
      return "left operation enabled by itself";
    case EventKind::kBusOff:
      return "bus-off";
    case EventKind::kHomingDone:
      return "homing done";
    case EventKind::kHomingFailed:
      return "homing failed";
    case EventKind::kNodeMissing:
      return "node missing";
  }
  return "unknown event";
}

}  // namespace gantry::canopen
