#include "trace_command.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <thread>

#include "arguments.hpp"
#include "gantry/csv.hpp"
#include "plan_command.hpp"

namespace gantry::cli {

namespace proto = daemon::protocol;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

Result<FetchedTrace> fetch_trace(ControlClient& client, double timeout_s,
                                 const std::function<void()>& pump) {
  auto fail = [](const std::string& why) { return Error{ErrorCode::kBadInput, why}; };
  if (!client.send_message({proto::ControlType::kTraceRequest, {}})) {
    return fail("gantryd's control socket takes no request");
  }
  FetchedTrace t;
  bool have_header = false;
  auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    auto m = client.next_message();
    if (!m) {
      if (client.closed()) return fail("gantryd: " + *client.closed());
      if (Clock::now() > deadline) return fail("no trace from gantryd in time");
      if (pump) pump();
      continue;
    }
    deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    if (m->type == proto::ControlType::kTraceHeader) {
      auto h = proto::decode_trace_header(m->payload);
      if (!h) return fail(h.error().message);
      t.header = std::move(h).value();
      t.rows.reserve(t.header.rows);
      have_header = true;
    } else if (m->type == proto::ControlType::kTraceRows) {
      if (!have_header) return fail("trace rows before the trace header");
      const Status rows =
          proto::decode_trace_rows(m->payload, static_cast<int>(t.header.axes.size()), &t.rows);
      if (!rows) return fail(rows.message());
    } else if (m->type == proto::ControlType::kTraceEnd) {
      const auto n = proto::decode_trace_end(m->payload);
      if (!have_header || !n || *n != t.rows.size() || *n != t.header.rows) {
        return fail("the trace ended after " + std::to_string(t.rows.size()) + " of " +
                    std::to_string(t.header.rows) + " rows");
      }
      return t;
    }
  }
}

void write_trace_csv(const FetchedTrace& t, std::ostream& out) {
  const proto::TraceHeader& h = t.header;
  const int axes = static_cast<int>(h.axes.size());
  const std::uint64_t total = h.rows + std::uint64_t{h.dropped};
  out << "# gantryd trace: job " << h.job_id << ", " << h.rows << " cycles of " << h.period_us
      << " us" << (h.complete ? "" : " (the job is still running)") << "\n";
  if (h.job_id == 0) {
    out << (h.rows == 0 ? "# no job has run since gantryd started\n"
                        : "# a jog by distance (job 0; flags 16 + 64 on its rows)\n");
  }
  if (h.dropped > 0) {
    out << "# the trace is full: the first " << h.rows << " of " << total
        << " cycles are kept ([trace] cycles = " << h.capacity << ")\n";
  }
  if (h.lost > 0) {
    out << "# " << h.lost
        << " cycles are missing: the RT loop's queue to the trace was full (a late housekeeping "
           "thread)\n";
  }
  out << "t,t_woke,job,index,flags";
  for (const auto& a : h.axes) {
    for (const char* c : {"_p", "_v", "_a", "_j", "_target", "_actual", "_following_error"}) {
      out << "," << a.name << c;
    }
  }
  out << "\n";
  const double period = h.period_us * 1e-6;
  const std::uint64_t first = t.rows.empty() ? 0 : t.rows.front().sync;
  for (const proto::TraceRow& r : t.rows) {
    out << format_number(static_cast<double>(r.sync - first) * period) << ","
        << format_number(static_cast<double>(r.time_us) * 1e-6) << "," << r.job_id << "," << r.index
        << "," << int{r.flags};
    for (int a = 0; a < axes; ++a) {
      out << "," << format_number(r.p[a]) << "," << format_number(r.v[a]) << ","
          << format_number(r.a[a]) << "," << format_number(r.j[a]) << ","
          << format_number(h.axes[a].to_mm(r.target[a]));
      if (r.actual_valid[a]) {
        const double actual = h.axes[a].to_mm(r.actual[a]);
        out << "," << format_number(actual) << "," << format_number(r.p[a] - actual);
      } else {
        out << ",,";
      }
    }
    out << "\n";
  }
}

namespace {

// scripts/plot_run.py: named by GANTRY_PLOT_SCRIPT, else next to this program in the build tree
// or where the package installs it.
std::optional<std::string> plot_script() {
  if (const char* env = std::getenv("GANTRY_PLOT_SCRIPT")) return std::string(env);
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return std::nullopt;
  for (const fs::path& p : {self.parent_path() / "../../../scripts/plot_run.py",
                            self.parent_path() / "../share/gantryd/plot_run.py"}) {
    if (fs::exists(p, ec)) return fs::weakly_canonical(p, ec).string();
  }
  return std::nullopt;
}

}  // namespace

std::optional<FetchedTrace> fetch_trace_from(const std::string& path, double timeout_s,
                                             const char* command, std::ostream& err,
                                             int* exit_code) {
  auto client = ControlClient::connect(path, 0);
  if (!client) {
    err << "gantryctl " << command << ": " << client.error().message << "\n";
    *exit_code = kExitUsage;
    return std::nullopt;
  }
  auto trace = fetch_trace(*client.value(), timeout_s,
                           [] { std::this_thread::sleep_for(std::chrono::milliseconds(1)); });
  if (!trace) {
    err << "gantryctl " << command << ": " << trace.error().message << "\n";
    *exit_code =
        trace.error().message == "no trace from gantryd in time" ? kExitTimeout : kExitRefused;
    return std::nullopt;
  }
  return std::move(trace).value();
}

int run_trace(int argc, char** argv, int first, std::ostream& out, std::ostream& err) {
  std::vector<OptionSpec> specs = {
      {"socket", "PATH", "gantryd's local control socket (default /run/gantryd/control)"},
      {"out", "FILE", "write the trace as CSV to FILE (required)"},
      {"plot", "PNG",
       "also plot planned vs actual and the following error per axis (python3-matplotlib)"},
      {"timeout", "S", "give up after S seconds without data (default 5)"},
      {"help", "", "show this help"},
  };
  auto given = Arguments::parse(specs, argc, argv, first);
  if (!given) {
    err << "gantryctl trace: " << given.error().message << "\n";
    return kExitUsage;
  }
  const Arguments& args = given.value();
  if (args.has("help")) {
    out << format_help(
        "usage: gantryctl trace --out RUN.csv [--plot RUN.png] [--socket PATH]\n\n"
        "Fetches the trace of the job running, or of the last one, from gantryd's control\n"
        "socket: per cycle the commanded position, velocity, acceleration, jerk and target of\n"
        "every axis, the drive's actual position and the following error (docs/trace.md).\n"
        "Exit code: 0 written, 1 no trace (none kept, or a new job replaced it meanwhile),\n"
        "2 usage error or an unwritable file, 4 no answer in time.",
        specs);
    return kExitOk;
  }
  if (!args.positional().empty()) {
    err << "gantryctl trace: unexpected argument '" << args.positional().front() << "'\n";
    return kExitUsage;
  }
  const auto csv_path = args.get("out");
  if (!csv_path) {
    err << "gantryctl trace: --out FILE is required\n";
    return kExitUsage;
  }
  double timeout_s = 5.0;
  if (auto t = args.get("timeout")) {
    char* end = nullptr;
    timeout_s = std::strtod(t->c_str(), &end);
    if (end == t->c_str() || *end != '\0' || !(timeout_s > 0) || !std::isfinite(timeout_s)) {
      err << "gantryctl trace: --timeout expects a positive number of seconds\n";
      return kExitUsage;
    }
  }
  int code = kExitOk;
  auto trace = fetch_trace_from(args.get("socket").value_or("/run/gantryd/control"), timeout_s,
                                "trace", err, &code);
  if (!trace) return code;
  {
    std::ofstream f(*csv_path);
    if (f) write_trace_csv(trace.value(), f);
    if (!f) {
      err << "gantryctl trace: " << *csv_path << ": cannot write the file\n";
      return kExitUsage;
    }
  }
  const proto::TraceHeader& h = trace.value().header;
  out << "wrote " << *csv_path << ": job " << h.job_id << ", " << h.rows << " cycles"
      << (h.complete ? "" : " (still running)") << "\n";
  if (h.dropped > 0) {
    out << "the trace is full: " << h.dropped << " later cycles of the job are not in it ([trace] "
        << "cycles = " << h.capacity << ")\n";
  }
  if (auto png = args.get("plot")) {
    const auto script = plot_script();
    if (!script) {
      err << "gantryctl trace: plot_run.py not found (set GANTRY_PLOT_SCRIPT to its path)\n";
      return kExitUsage;
    }
    const std::string cmd = "/usr/bin/python3 '" + *script + "' '" + *csv_path + "' '" + *png + "'";
    if (csv_path->find('\'') != std::string::npos || png->find('\'') != std::string::npos) {
      err << "gantryctl trace: file names with a ' cannot be plotted\n";
      return kExitUsage;
    }
    out.flush();
    if (std::system(cmd.c_str()) != 0) {
      err << "gantryctl trace: plotting failed (" << cmd << ")\n";
      return kExitUsage;
    }
  }
  return kExitOk;
}

}  // namespace gantry::cli
