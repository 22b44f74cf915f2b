#pragma once
// The configuration decides where the axes may go and how fast, and a --job file what they do:
// a file someone else can change is a way to move the machine. Such a file is opened without
// following a symbolic link in its last component (O_NOFOLLOW), and the opened descriptor is
// checked (fstat), not the path, so nothing can be swapped in between the check and the read:
// a regular file, owned by root or by the user gantryd runs as, that neither group nor others
// can write. check_* decide from the facts (pure); read_trusted_file does the I/O.

#include <cstdint>
#include <string>

#include "gantry/result.hpp"

namespace gantry::daemon::config {

// What fstat says about the opened file.
struct FileFacts {
  std::uint32_t mode = 0;   // st_mode (type and permission bits)
  std::uint32_t owner = 0;  // st_uid
};

// An error (kBadInput) when `mode` (st_mode) lets group or others write the file, else OK.
// `what` names the file in the message ("the configuration", "the job file").
Status check_config_permissions(std::uint32_t mode, const std::string& path,
                                const char* what = "the configuration");

// The whole check of an opened file: its type, its owner (root or `service_uid`, the effective
// user of gantryd) and its mode; an error (kBadInput) names what is wrong and the fix.
Status check_trusted_file(const FileFacts& facts, const std::string& path,
                          std::uint32_t service_uid, const char* what);

// Opens `path` (O_NOFOLLOW, non-blocking, so a FIFO cannot stall the daemon), checks the open
// descriptor with check_trusted_file and reads the whole file through it.
Result<std::string> read_trusted_file(const std::string& path, const char* what);

}  // namespace gantry::daemon::config
