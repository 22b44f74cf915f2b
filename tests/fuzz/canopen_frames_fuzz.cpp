// The CANopen master's frame parsing (SDO responses, EMCY, TPDO, heartbeat, boot-up) fed with
// arbitrary frames while it boots and cycles three drives: no input may crash it or trip a
// sanitizer.
#include <cstdint>
#include <cstring>

#include "gantry/canopen/master.hpp"

namespace {
class Discard final : public gantry::can::FrameSink {
 public:
  void push(const gantry::can::Frame&) override {}
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gantry;
  canopen::MasterConfig mc;
  for (int i = 1; i <= 3; ++i) {
    canopen::DriveSetup d;
    d.node_id = static_cast<std::uint8_t>(i);
    mc.drives.push_back(d);
  }
  canopen::Master master(mc);
  Discard out;
  std::int64_t now = 1'000'000'000;
  master.start(now);
  const std::int32_t targets[3] = {1000, -2000, 3000};
  // Each input record: 2 bytes id (11 bit), 1 byte length, up to 8 data bytes, 1 byte time step.
  std::size_t i = 0;
  while (i + 4 <= size) {
    can::Frame f;
    f.id = static_cast<std::uint32_t>((data[i] | (data[i + 1] << 8)) & 0x7FF);
    f.len = static_cast<std::uint8_t>(data[i + 2] % 9);
    i += 3;
    for (int b = 0; b < f.len && i < size; ++b) f.data[b] = data[i++];
    const std::uint8_t step = i < size ? data[i++] : 1;
    now += std::int64_t{step} * 100'000;
    master.on_frame(f, now, out);
    master.poll(now, out);
    if (step & 1) master.enable(now);
    if (master.booted()) master.cycle(now, targets, out);
    while (master.pop_event()) {
    }
  }
  return 0;
}
