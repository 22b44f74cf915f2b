#include "gantry/can/frame_text.hpp"

#include <cstdio>

namespace gantry::can {

std::string to_cansend(const Frame& frame) {
  char buf[32];
  int n = std::snprintf(buf, sizeof buf, "%03X#", static_cast<unsigned>(frame.id));
  if (frame.rtr) {
    buf[n++] = 'R';
  } else {
    for (int i = 0; i < frame.len && i < 8; ++i) {
      n += std::snprintf(buf + n, sizeof buf - n, "%02X", frame.data[i]);
    }
  }
  return std::string(buf, n);
}

namespace {
int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}
}  // namespace

std::optional<Frame> parse_cansend(std::string_view text) {
  const auto hash = text.find('#');
  if (hash == std::string_view::npos || hash == 0 || hash > 3) return std::nullopt;
  Frame f;
  for (char c : text.substr(0, hash)) {
    const int v = hex_value(c);
    if (v < 0) return std::nullopt;
    f.id = f.id * 16 + static_cast<std::uint32_t>(v);
  }
  if (f.id > kStandardIdMask) return std::nullopt;
  std::string_view data = text.substr(hash + 1);
  if (data == "R" || data == "r") {
    f.rtr = true;
    return f;
  }
  int nibbles = 0;
  for (char c : data) {
    if (c == '.') continue;
    const int v = hex_value(c);
    if (v < 0 || nibbles >= 16) return std::nullopt;
    if (nibbles % 2 == 0) {
      f.data[nibbles / 2] = static_cast<std::uint8_t>(v << 4);
    } else {
      f.data[nibbles / 2] = static_cast<std::uint8_t>(f.data[nibbles / 2] | v);
    }
    ++nibbles;
  }
  if (nibbles % 2 != 0) return std::nullopt;
  f.len = static_cast<std::uint8_t>(nibbles / 2);
  return f;
}

}  // namespace gantry::can
