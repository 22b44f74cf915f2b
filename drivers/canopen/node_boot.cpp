#include "gantry/canopen/node_boot.hpp"

#include <cstdio>
#include <utility>

#include "gantry/canopen/cia301.hpp"
#include "gantry/canopen/cia402.hpp"
#include "gantry/canopen/pdo.hpp"

namespace gantry::canopen {

std::optional<InterpolationPeriod> interpolation_period(std::uint32_t period_us) {
  if (period_us == 0) return std::nullopt;
  std::uint32_t units = period_us;
  int exponent = -6;
  // Strip trailing zeros into the exponent until the units fit the byte.
  while (units % 10 == 0 && exponent < 0) {
    units /= 10;
    ++exponent;
  }
  if (units > 255) return std::nullopt;
  return InterpolationPeriod{static_cast<std::uint8_t>(units), static_cast<std::int8_t>(exponent)};
}

std::string describe(const BootStep& s) {
  char buf[80];
  switch (s.kind) {
    case BootStepKind::kNmt:
      std::snprintf(buf, sizeof buf, "NMT %s", to_string(s.nmt));
      break;
    case BootStepKind::kRead:
      std::snprintf(buf, sizeof buf, "read 0x%04X:%02X", s.index, s.subindex);
      break;
    case BootStepKind::kConfirm:
      std::snprintf(buf, sizeof buf, "read 0x%04X:%02X, expect %u", s.index, s.subindex, s.value);
      break;
    case BootStepKind::kWrite:
      std::snprintf(buf, sizeof buf, "write 0x%04X:%02X = 0x%0*X", s.index, s.subindex, s.size * 2,
                    s.value);
      break;
  }
  return buf;
}

const char* to_string(BootPhase phase) {
  switch (phase) {
    case BootPhase::kIdle:
      return "idle";
    case BootPhase::kRunning:
      return "running";
    case BootPhase::kDone:
      return "done";
    case BootPhase::kFailed:
      return "failed";
  }
  return "unknown";
}

Result<std::vector<BootStep>> NodeBoot::plan(const DriveSetup& c) {
  std::vector<BootStep> s;
  const auto period = interpolation_period(c.cycle_period_us);
  if (!period) {
    return Error{ErrorCode::kBadInput,
                 "cycle period of " + std::to_string(c.cycle_period_us) +
                     " us cannot be written to 0x60C2 (units must fit one byte)"};
  }
  auto read = [&](std::string name, std::uint16_t index, std::uint8_t sub, BootCheck check) {
    s.push_back({std::move(name), BootStepKind::kRead, index, sub, 0, 0, check, {}});
  };
  auto write = [&](std::string name, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                   std::uint8_t size) {
    s.push_back(
        {std::move(name), BootStepKind::kWrite, index, sub, value, size, BootCheck::kNone, {}});
  };
  auto nmt = [&](std::string name, NmtCommand cmd) {
    s.push_back({std::move(name), BootStepKind::kNmt, 0, 0, 0, 0, BootCheck::kNone, cmd});
  };
  const std::uint8_t node = c.node_id;

  // Reading rather than waiting for a boot-up frame: the drive may have booted long before us.
  read("device type", od::kDeviceType, 0, BootCheck::kDeviceType);
  read("identity: vendor id", od::kIdentity, 1, BootCheck::kVendorId);
  read("identity: product code", od::kIdentity, 2, BootCheck::kProductCode);
  read("identity: revision", od::kIdentity, 3, BootCheck::kRevision);
  read("identity: serial number", od::kIdentity, 4, BootCheck::kSerial);
  nmt("enter pre-operational", NmtCommand::kEnterPreOperational);

  // CiA 301 only accepts a new mapping while the PDO is invalid and its count is zero.
  write("RPDO1 disable", rpdo_communication(0), 1, kPdoCobIdInvalid | rpdo_cob_id(0, node), 4);
  write("RPDO1 transmission type", rpdo_communication(0), 2, kTransmissionSynchronous, 1);
  write("RPDO1 clear mapping", rpdo_mapping(0), 0, 0, 1);
  write("RPDO1 map controlword", rpdo_mapping(0), 1, pdo_mapping_entry(od::kControlword, 0, 16), 4);
  write("RPDO1 map target position", rpdo_mapping(0), 2,
        pdo_mapping_entry(od::kTargetPosition, 0, 32), 4);
  write("RPDO1 mapping count", rpdo_mapping(0), 0, 2, 1);
  write("RPDO1 enable", rpdo_communication(0), 1, rpdo_cob_id(0, node), 4);

  write("TPDO1 disable", tpdo_communication(0), 1, kPdoCobIdInvalid | tpdo_cob_id(0, node), 4);
  write("TPDO1 transmission type", tpdo_communication(0), 2, kTransmissionSynchronous, 1);
  write("TPDO1 clear mapping", tpdo_mapping(0), 0, 0, 1);
  write("TPDO1 map statusword", tpdo_mapping(0), 1, pdo_mapping_entry(od::kStatusword, 0, 16), 4);
  write("TPDO1 map position actual", tpdo_mapping(0), 2,
        pdo_mapping_entry(od::kPositionActual, 0, 32), 4);
  write("TPDO1 mapping count", tpdo_mapping(0), 0, 2, 1);
  write("TPDO1 enable", tpdo_communication(0), 1, tpdo_cob_id(0, node), 4);

  // Unused PDOs would otherwise keep their factory mapping and load the bus.
  for (int n = 1; n < 4; ++n) {
    write("RPDO" + std::to_string(n + 1) + " disable", rpdo_communication(n), 1,
          kPdoCobIdInvalid | rpdo_cob_id(n, node), 4);
  }
  for (int n = 1; n < 4; ++n) {
    write("TPDO" + std::to_string(n + 1) + " disable", tpdo_communication(n), 1,
          kPdoCobIdInvalid | tpdo_cob_id(n, node), 4);
  }

  write("modes of operation", od::kModesOfOperation, 0,
        static_cast<std::uint8_t>(c.mode_of_operation), 1);
  s.push_back({"confirm modes of operation display",
               BootStepKind::kConfirm,
               od::kModesDisplay,
               0,
               static_cast<std::uint8_t>(c.mode_of_operation),
               1,
               BootCheck::kNone,
               {}});
  write("interpolation time period: units", od::kInterpolationPeriod, 1, period->units, 1);
  write("interpolation time period: exponent", od::kInterpolationPeriod, 2,
        static_cast<std::uint8_t>(period->exponent), 1);
  write("consumer heartbeat (watch the master)", od::kConsumerHeartbeatTime, 1,
        (std::uint32_t{c.master_node_id} << 16) | c.master_heartbeat_timeout_ms, 4);
  write("producer heartbeat", od::kProducerHeartbeatTime, 0, c.producer_heartbeat_ms, 2);
  write("abort connection option", od::kAbortConnectionOption, 0,
        static_cast<std::uint16_t>(c.abort_connection_option), 2);
  write("following error window", od::kFollowingErrorWindow, 0, c.following_error_window, 4);
  if (c.following_error_timeout_ms) {
    write("following error timeout", od::kFollowingErrorTimeout, 0, *c.following_error_timeout_ms,
          2);
  }
  for (const VendorWrite& v : c.vendor_writes) {
    char name[32];
    std::snprintf(name, sizeof name, "vendor write 0x%04X:%02X", v.index, v.subindex);
    write(name, v.index, v.subindex, v.value, v.size);
  }
  nmt("start", NmtCommand::kStart);
  return s;
}

NodeBoot::NodeBoot(const DriveSetup& setup) : setup_(setup) {
  Result<std::vector<BootStep>> steps = plan(setup);
  if (steps) {
    steps_ = std::move(steps).value();
  } else {
    plan_error_ = steps.error().message;
  }
}

void NodeBoot::start(std::int64_t) {
  ++epoch_;
  index_ = 0;
  waiting_ = false;
  answer_.reset();
  confirm_attempts_ = 0;
  failure_.clear();
  failure_abort_ = 0;
  identity_ = {};
  phase_ = BootPhase::kRunning;
  if (steps_.empty()) fail("node " + std::to_string(setup_.node_id) + ": " + plan_error_, 0);
}

std::string NodeBoot::progress() const {
  char buf[48];
  switch (phase_) {
    case BootPhase::kIdle:
      return "not started";
    case BootPhase::kDone:
      return "done";
    case BootPhase::kFailed:
      return "failed: " + failure_;
    case BootPhase::kRunning:
      break;
  }
  std::snprintf(buf, sizeof buf, "step %zu/%zu: ", index_ + 1, steps_.size());
  const BootStep& s = steps_[index_];
  return buf + s.name + " (" + describe(s) + ")";
}

void NodeBoot::fail(std::string why, std::uint32_t abort_code) {
  phase_ = BootPhase::kFailed;
  failure_ = std::move(why);
  failure_abort_ = abort_code;
}

void NodeBoot::evaluate(const SdoResult& r) {
  const BootStep& s = steps_[index_];
  char head[160];
  std::snprintf(head, sizeof head, "node %u boot step %zu/%zu '%s' (%s): ", setup_.node_id,
                index_ + 1, steps_.size(), s.name.c_str(), describe(s).c_str());
  if (!r.ok()) {
    fail(head + r.message, r.abort_code);
    return;
  }
  const std::uint32_t v = r.as_u32();
  switch (s.check) {
    case BootCheck::kDeviceType:
      identity_.device_type = v;
      if (setup_.require_cia402_profile && (v & 0xFFFF) != kCia402Profile) {
        char why[96];
        std::snprintf(why, sizeof why,
                      "device type 0x%08X is not a CiA 402 drive (profile %u, expected 402)", v,
                      v & 0xFFFF);
        fail(head + std::string(why), 0);
        return;
      }
      break;
    case BootCheck::kVendorId:
      identity_.vendor_id = v;
      break;
    case BootCheck::kProductCode:
      identity_.product_code = v;
      break;
    case BootCheck::kRevision:
      identity_.revision = v;
      break;
    case BootCheck::kSerial:
      identity_.serial = v;
      break;
    case BootCheck::kNone:
      break;
  }
  if (s.kind == BootStepKind::kConfirm) {
    const std::uint32_t mask = s.size >= 4 ? 0xFFFFFFFFu : ((1u << (8 * s.size)) - 1);
    if ((v & mask) != s.value) {
      // Some drives switch modes a few cycles after the write; ask again before giving up.
      if (++confirm_attempts_ < setup_.mode_confirm_attempts) return;  // same step again
      char why[96];
      std::snprintf(why, sizeof why, "the drive reports %u after %d reads, expected %u", v & mask,
                    confirm_attempts_, s.value);
      fail(head + std::string(why), 0);
      return;
    }
  }
  confirm_attempts_ = 0;
  ++index_;
}

void NodeBoot::poll(std::int64_t, SdoClient& sdo, can::FrameSink& out) {
  while (phase_ == BootPhase::kRunning) {
    if (waiting_) {
      if (!answer_) return;
      waiting_ = false;
      SdoResult r = std::move(*answer_);
      answer_.reset();
      evaluate(r);
      continue;
    }
    if (index_ >= steps_.size()) {
      phase_ = BootPhase::kDone;
      return;
    }
    const BootStep& s = steps_[index_];
    if (s.kind == BootStepKind::kNmt) {
      out.push(make_nmt_command(s.nmt, setup_.node_id));
      ++index_;
      continue;
    }
    const unsigned epoch = epoch_;
    auto done = [this, epoch](const SdoResult& r) {
      if (epoch == epoch_) answer_ = r;
    };
    waiting_ = true;
    if (s.kind == BootStepKind::kWrite) {
      sdo.download(setup_.node_id, s.index, s.subindex, s.value, s.size, done);
    } else {
      sdo.upload(setup_.node_id, s.index, s.subindex, done);
    }
    return;
  }
}

}  // namespace gantry::canopen
