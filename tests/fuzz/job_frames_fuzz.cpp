// The job protocol's frame decoder on arbitrary frames: every frame decodes to a command or a
// rejection, never a crash.
#include <cstdint>

#include "protocol/command.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gantry;
  std::size_t i = 0;
  while (i + 1 <= size) {
    can::Frame f;
    f.id = 0x680;
    f.len = static_cast<std::uint8_t>(data[i++] % 9);
    for (int b = 0; b < f.len && i < size; ++b) f.data[b] = data[i++];
    (void)daemon::protocol::decode_command(f);
  }
  return 0;
}
