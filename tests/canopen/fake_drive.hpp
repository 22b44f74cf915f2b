#pragma once
// A scripted CiA 402 drive for the master's tests and the benchmark: an object dictionary behind an
// SDO server (expedited download/upload, segmented upload), NMT, RPDO1/TPDO1 and a minimal CiA 402
// state machine applied at SYNC. Faults, silences and aborts are switched on by the test. It is
// deliberately small; the full simulated drive lives in sim/.

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "gantry/can/frame.hpp"
#include "gantry/can/frame_sink.hpp"

namespace gantry::canopen::testing {

struct SdoWrite {
  std::uint16_t index;
  std::uint8_t subindex;
  std::uint32_t value;
  std::uint8_t size;
  bool operator==(const SdoWrite&) const = default;
};

class FakeDrive {
 public:
  using Key = std::pair<std::uint16_t, std::uint8_t>;
  struct Entry {
    std::uint32_t value = 0;
    std::uint8_t size = 4;
    std::string text;  // non-empty: a string object (segmented upload when longer than 4)
    bool writable = true;
  };

  explicit FakeDrive(std::uint8_t node) : node_(node) {
    od_[{0x1000, 0}] = {0x00020192, 4, {}, false};  // CiA 402 servo
    od_[{0x1018, 1}] = {0x000000AB, 4, {}, false};
    od_[{0x1018, 2}] = {0x00001234, 4, {}, false};
    od_[{0x1018, 3}] = {0x00010002, 4, {}, false};
    od_[{0x1018, 4}] = {0x0BADCAFE, 4, {}, false};
    od_[{0x1008, 0}] = {0, 0, "gantry fake servo drive FD-1", false};
    od_[{0x1017, 0}] = {100, 2, {}, true};
    od_[{0x6060, 0}] = {0, 1, {}, true};
    od_[{0x6061, 0}] = {0, 1, {}, false};
  }

  std::uint8_t node() const { return node_; }
  std::map<Key, Entry>& od() { return od_; }
  const std::vector<SdoWrite>& writes() const { return writes_; }

  // --- fault injection ---
  std::map<Key, std::uint32_t> abort_write;  // write of this object answers with this abort code
  std::map<Key, std::uint32_t> abort_read;
  int ignore_sdo = 0;            // swallow the next n SDO requests (timeouts)
  bool mute_tpdo = false;        // answer SYNC without TPDO1
  bool refuse_mode = false;      // 0x6061 keeps showing 0 whatever 0x6060 says
  bool stuck = false;            // CiA 402 state never changes
  bool answer_sdo_only = false;  // no PDO traffic at all
  bool off = false;              // not powered: hears and sends nothing (power_on() ends it)
  // Homing (mode 6): SYNCs from the bit 4 edge to homing attained, moving homing_step counts a
  // SYNC, then the position becomes the home offset (0x607C); or bit 13 instead; or never done.
  int homing_syncs = 5;
  std::int32_t homing_step = 100;
  bool homing_error = false;
  bool homing_never = false;
  std::uint16_t mode_display() const {
    auto it = od_.find({0x6061, 0});
    return it == od_.end() ? 0 : static_cast<std::uint16_t>(it->second.value);
  }

  void inject_fault(can::FrameSink& out) {
    sw_state_ = kFault;
    can::Frame f;
    f.id = 0x080 + node_;
    f.len = 8;
    can::put_u16(&f.data[0], 0x8611);
    f.data[2] = 0x21;
    out.push(f);
  }

  std::uint16_t statusword() const { return sw_state_; }
  std::int32_t actual() const { return actual_; }
  void set_actual(std::int32_t v) { actual_ = v; }
  std::int32_t target() const { return target_; }
  std::uint16_t controlword() const { return cw_; }
  std::uint8_t nmt() const { return nmt_; }
  // Target the drive held at the SYNC where it entered operation enabled.
  std::int32_t target_at_enable() const { return target_at_enable_; }
  std::int32_t actual_at_enable() const { return actual_at_enable_; }
  int enables() const { return enables_; }
  int syncs() const { return syncs_; }
  std::vector<std::uint16_t>& controlwords_at_sync() { return cw_log_; }

  can::Frame heartbeat() const {
    can::Frame f;
    f.id = 0x700 + node_;
    f.len = 1;
    f.data[0] = nmt_;
    return f;
  }
  // Powered (again): boot-up frame, pre-operational, as after a power cycle.
  void power_on(can::FrameSink& out) {
    off = false;
    boot_up(out);
  }
  void boot_up(can::FrameSink& out) {
    if (off) return;
    nmt_ = 0x00;
    out.push(heartbeat());
    nmt_ = 0x7F;
  }

  // Produces the drive's heartbeat on its own 0x1017 period.
  void tick(std::int64_t now, can::FrameSink& out) {
    if (off) return;
    const std::int64_t period = std::int64_t{od_[{0x1017, 0}].value} * 1'000'000;
    if (period <= 0) return;
    if (now >= next_heartbeat_) {
      out.push(heartbeat());
      next_heartbeat_ = now + period;
    }
  }

  void on_frame(const can::Frame& f, can::FrameSink& out) {
    if (off) return;
    if (f.id == 0x000 && f.len == 2 && (f.data[1] == 0 || f.data[1] == node_)) {
      on_nmt(f.data[0], out);
    } else if (f.id == 0x600u + node_ && f.len == 8) {
      if (ignore_sdo > 0) {
        --ignore_sdo;
        return;
      }
      on_sdo(f, out);
    } else if (f.id == 0x200u + node_ && f.len >= 6 && nmt_ == 0x05 && !answer_sdo_only) {
      cw_ = can::get_u16(&f.data[0]);
      target_ = can::get_i32(&f.data[2]);
    } else if (f.id == 0x080 && nmt_ == 0x05 && !answer_sdo_only) {
      on_sync(out);
    }
  }

 private:
  static constexpr std::uint16_t kSwitchOnDisabled = 0x0240;
  static constexpr std::uint16_t kReady = 0x0221;
  static constexpr std::uint16_t kSwitchedOn = 0x0223;
  static constexpr std::uint16_t kEnabled = 0x1227;
  static constexpr std::uint16_t kQuickStop = 0x0207;
  static constexpr std::uint16_t kFault = 0x0208;

  void on_nmt(std::uint8_t cmd, can::FrameSink& out) {
    switch (cmd) {
      case 0x01:
        nmt_ = 0x05;
        break;
      case 0x02:
        nmt_ = 0x04;
        break;
      case 0x80:
        nmt_ = 0x7F;
        break;
      case 0x81:
      case 0x82:
        boot_up(out);
        break;
      default:
        break;
    }
  }

  void apply_controlword() {
    const std::uint16_t cw = cw_;
    const bool edge = (cw & 0x80) && !(last_sync_cw_ & 0x80);
    last_sync_cw_ = cw;
    if (record_controlwords) cw_log_.push_back(cw);
    if (stuck) return;
    if (sw_state_ == kFault) {
      if (edge) sw_state_ = kSwitchOnDisabled;
      return;
    }
    if ((cw & 0x02) == 0) {
      sw_state_ = kSwitchOnDisabled;   // disable voltage
    } else if ((cw & 0x06) == 0x02) {  // quick stop
      sw_state_ = sw_state_ == kEnabled || sw_state_ == kQuickStop ? kQuickStop : kSwitchOnDisabled;
    } else if ((cw & 0x07) == 0x06) {  // shutdown
      if (sw_state_ != kQuickStop) sw_state_ = kReady;
    } else if ((cw & 0x0F) == 0x07) {  // switch on / disable operation
      if (sw_state_ == kReady || sw_state_ == kEnabled) sw_state_ = kSwitchedOn;
    } else if ((cw & 0x0F) == 0x0F) {  // enable operation
      if (sw_state_ == kSwitchedOn) {
        sw_state_ = kEnabled;
        ++enables_;
        target_at_enable_ = target_;
        actual_at_enable_ = actual_;
      }
    }
  }

  void on_sync(can::FrameSink& out) {
    ++syncs_;
    apply_controlword();
    if (sw_state_ == kEnabled && mode_display() == 6) {
      step_homing();
    } else if (sw_state_ == kEnabled) {
      actual_ = target_;  // an ideal axis
    }
    if (sw_state_ != kEnabled) homing_ = 0;
    if (mute_tpdo) return;
    can::Frame t;
    t.id = 0x180 + node_;
    t.len = 6;
    can::put_u16(&t.data[0], reported_statusword());
    can::put_i32(&t.data[2], actual_);
    out.push(t);
  }

  // Homing status bits (CiA 402): 0 not started (10), 1 in progress (-), 2 attained (12 + 10),
  // 3 error (13 + 10).
  std::uint16_t reported_statusword() const {
    if (sw_state_ != kEnabled || mode_display() != 6) return sw_state_;
    static constexpr std::uint16_t bits[] = {0x0400, 0x0000, 0x1400, 0x2400};
    return static_cast<std::uint16_t>((sw_state_ & ~0x1000) | bits[homing_]);
  }

  void step_homing() {
    const bool start = (cw_ & 0x10) && !(homing_cw_ & 0x10);
    homing_cw_ = cw_;
    if (start) {
      homing_ = 1;
      homing_count_ = 0;
    }
    if (!(cw_ & 0x10)) {
      if (homing_ == 1) homing_ = 0;  // interrupted
      return;
    }
    if (homing_ != 1) return;
    actual_ += homing_step;
    if (homing_never || ++homing_count_ < homing_syncs) return;
    if (homing_error) {
      homing_ = 3;
      return;
    }
    homing_ = 2;
    actual_ = static_cast<std::int32_t>(od_[{0x607C, 0}].value);
  }

  void reply(can::FrameSink& out, std::uint8_t cmd, std::uint16_t index, std::uint8_t sub,
             std::uint32_t value) {
    can::Frame r;
    r.id = 0x580 + node_;
    r.len = 8;
    r.data[0] = cmd;
    can::put_u16(&r.data[1], index);
    r.data[3] = sub;
    can::put_u32(&r.data[4], value);
    out.push(r);
  }

  void on_sdo(const can::Frame& f, can::FrameSink& out) {
    const std::uint8_t cmd = f.data[0];
    const std::uint16_t index = can::get_u16(&f.data[1]);
    const std::uint8_t sub = f.data[3];
    const Key key{index, sub};
    if ((cmd & 0xE0) == 0x20) {  // download initiate, expedited
      const std::uint8_t size = (cmd & 0x01) ? static_cast<std::uint8_t>(4 - ((cmd >> 2) & 3)) : 4;
      std::uint32_t value = 0;
      for (int i = 0; i < size; ++i) value |= std::uint32_t{f.data[4 + i]} << (8 * i);
      if (auto a = abort_write.find(key); a != abort_write.end()) {
        reply(out, 0x80, index, sub, a->second);
        return;
      }
      auto it = od_.find(key);
      if (it != od_.end() && !it->second.writable) {
        reply(out, 0x80, index, sub, 0x06010002);
        return;
      }
      writes_.push_back({index, sub, value, size});
      od_[key] = {value, size, {}, true};
      if (key == Key{0x6060, 0} && !refuse_mode) od_[{0x6061, 0}] = {value, 1, {}, false};
      reply(out, 0x60, index, sub, 0);
    } else if (cmd == 0x40) {  // upload initiate
      if (auto a = abort_read.find(key); a != abort_read.end()) {
        reply(out, 0x80, index, sub, a->second);
        return;
      }
      auto it = od_.find(key);
      if (it == od_.end()) {
        reply(out, 0x80, index, sub, 0x06020000);
        return;
      }
      const Entry& e = it->second;
      if (!e.text.empty()) {
        segment_data_ = e.text;
        segment_pos_ = 0;
        reply(out, 0x41, index, sub, static_cast<std::uint32_t>(e.text.size()));
        return;
      }
      const std::uint8_t n = static_cast<std::uint8_t>(4 - e.size);
      reply(out, static_cast<std::uint8_t>(0x43 | (n << 2)), index, sub, e.value);
    } else if ((cmd & 0xE0) == 0x60) {  // upload segment request
      const bool toggle = (cmd & 0x10) != 0;
      can::Frame r;
      r.id = 0x580 + node_;
      r.len = 8;
      const std::size_t left = segment_data_.size() - segment_pos_;
      const std::size_t n = left < 7 ? left : 7;
      for (std::size_t i = 0; i < n; ++i) {
        r.data[1 + i] = static_cast<std::uint8_t>(segment_data_[segment_pos_ + i]);
      }
      segment_pos_ += n;
      const bool last = segment_pos_ >= segment_data_.size();
      const bool sent_toggle = flip_toggle ? !toggle : toggle;
      r.data[0] =
          static_cast<std::uint8_t>((sent_toggle ? 0x10 : 0) | ((7 - n) << 1) | (last ? 1 : 0));
      out.push(r);
    } else if (cmd == 0x80) {
      aborts_received.push_back(can::get_u32(&f.data[4]));
    } else {
      reply(out, 0x80, index, sub, 0x05040001);
    }
  }

 public:
  bool record_controlwords = true;  // off where allocation is measured
  bool flip_toggle = false;         // answer segments with the wrong toggle bit
  std::vector<std::uint32_t> aborts_received;

 private:
  std::uint8_t node_;
  std::map<Key, Entry> od_;
  std::vector<SdoWrite> writes_;
  std::uint8_t nmt_ = 0x7F;
  std::uint16_t sw_state_ = kSwitchOnDisabled;
  std::uint16_t cw_ = 0;
  std::uint16_t last_sync_cw_ = 0;
  std::int32_t actual_ = 0;
  std::int32_t target_ = 0;
  int homing_ = 0;
  int homing_count_ = 0;
  std::uint16_t homing_cw_ = 0;
  std::int32_t target_at_enable_ = 0;
  std::int32_t actual_at_enable_ = 0;
  int enables_ = 0;
  int syncs_ = 0;
  std::int64_t next_heartbeat_ = 0;
  std::vector<std::uint16_t> cw_log_;
  std::string segment_data_;
  std::size_t segment_pos_ = 0;
};

}  // namespace gantry::canopen::testing
