#pragma once
// The configuration decides where the axes may go and how fast: a file others can write is a
// way to move the machine. The caller stats the file; this decides on the mode bits.

#include <cstdint>
#include <optional>
#include <string>

namespace gantry::daemon::config {

// An error message when `mode` (st_mode) lets group or others write the file, else nothing.
std::optional<std::string> check_config_permissions(std::uint32_t mode, const std::string& path);

}  // namespace gantry::daemon::config
