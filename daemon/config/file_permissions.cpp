#include "config/file_permissions.hpp"

#include <cstdio>

namespace gantry::daemon::config {

std::optional<std::string> check_config_permissions(std::uint32_t mode, const std::string& path) {
  constexpr std::uint32_t kGroupWrite = 0020;
  constexpr std::uint32_t kOtherWrite = 0002;
  if ((mode & (kGroupWrite | kOtherWrite)) == 0) return std::nullopt;
  char perms[8];
  std::snprintf(perms, sizeof perms, "%04o", static_cast<unsigned>(mode & 07777));
  return path + ": mode " + perms + " lets " +
         ((mode & kGroupWrite) && (mode & kOtherWrite) ? "group and others"
          : (mode & kGroupWrite)                       ? "the group"
                                                       : "others") +
         " write the configuration; refusing it (fix with: chmod go-w " + path + ")";
}

}  // namespace gantry::daemon::config
