#include "gantry/sim/setpoint_record.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace gantry::sim {

Status write_csv(const std::vector<SetpointSample>& samples, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr)
    return {ErrorCode::kSystem, "cannot open " + path + ": " + std::strerror(errno)};
  std::fputs("node,sync,time_ns,target,actual,followed\n", f);
  for (const SetpointSample& s : samples) {
    std::fprintf(f, "%u,%llu,%lld,%d,%d,%d\n", unsigned{s.node},
                 static_cast<unsigned long long>(s.sync_count), static_cast<long long>(s.time_ns),
                 s.target, s.actual, s.followed ? 1 : 0);
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) {
    return {ErrorCode::kSystem, "cannot write " + path + ": " + std::strerror(errno)};
  }
  return Status::ok();
}

}  // namespace gantry::sim
