#pragma once
// Rate limit for log lines of one kind (a bus event, an error frame, a CANopen event of one node):
// at most `burst` lines per window, the rest counted and told with the next line of that kind
// let through, or, if none comes, in a summary once the window is over. A flooded bus then
// shows in the log as a few lines with counts instead of thousands of lines. Housekeeping thread
// only (it allocates per new kind).

#include <cstdint>
#include <functional>
#include <map>
#include <string>

namespace gantry::runtime {

class LogLimiter {
 public:
  explicit LogLimiter(int burst = 5, std::int64_t window_ns = 1'000'000'000)
      : burst_(burst), window_ns_(window_ns) {}

  // Whether a line of `kind` may go to the log at `now`; if so, *suppressed gets how many of that
  // kind were held back since the last one logged. `label` names the kind in summaries.
  bool allow(std::uint64_t kind, std::int64_t now, const std::string& label,
             std::uint64_t* suppressed);
  // For every kind whose window is over with lines held back: f(label, count), then forgets them.
  void flush(std::int64_t now, const std::function<void(const std::string&, std::uint64_t)>& f);
  std::uint64_t suppressed_total() const { return suppressed_total_; }

 private:
  struct Kind {
    std::int64_t window_start = 0;
    int in_window = 0;
    std::uint64_t held = 0;
    std::string label;
  };
  int burst_;
  std::int64_t window_ns_;
  std::map<std::uint64_t, Kind> kinds_;
  std::uint64_t suppressed_total_ = 0;
};

}  // namespace gantry::runtime
