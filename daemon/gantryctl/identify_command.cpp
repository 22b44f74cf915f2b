#include "identify_command.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <limits>
#include <optional>
#include <sstream>
#include <thread>
#include <utility>
#include <vector>

#include "arguments.hpp"
#include "bus_commands.hpp"
#include "machine_axes.hpp"
#include "plan_command.hpp"
#include "trace_command.hpp"

namespace gantry::cli {

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

// An empty cell (an actual the drive did not report in time) reads as NaN.
bool read_cell(const std::string& cell, double& out) {
  if (cell.empty()) {
    out = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  char* end = nullptr;
  out = std::strtod(cell.c_str(), &end);
  return end != cell.c_str() && *end == '\0' && std::isfinite(out);
}

constexpr unsigned kLastOfJob = 2;       // the trace's `flags`: the axes rest afterwards
constexpr unsigned kJogByDistance = 64;  // a row of a jog by distance (the excitation move)

// The excitation's defaults (docs/vibration.md, "Identifying the mode"): a short move at the
// axis's full jerk ends in jerk steps that ring every mode well below 1 / (2T), T = (D / 2J)^(1/3)
// the length of its jerk phases; the velocity is only its cap, above what the move reaches.
constexpr double kExciteDistanceMm = 1.0;
constexpr double kExciteVelocity = 25.0;

// Waits for the trace of the excitation move to end (the move and [trace] settle_cycles at rest)
// and returns it; a trace that stops growing for `timeout_s` before then, or that a job replaced,
// is an error on `err` and nothing.
std::optional<FetchedTrace> excitation_trace(const std::string& socket, double timeout_s,
                                             std::ostream& err, int* code) {
  using Clock = std::chrono::steady_clock;
  std::uint32_t rows = 0;
  auto grown = Clock::now();
  for (;;) {
    auto trace = fetch_trace_from(socket, timeout_s, "identify", err, code);
    if (!trace) return std::nullopt;
    if (trace->header.job_id != 0 || trace->rows.empty() ||
        !(trace->rows.front().flags & kJogByDistance)) {
      err << "gantryctl identify: the trace is not the excitation move's (job "
          << trace->header.job_id << " ran since): run identify --excite again\n";
      *code = kExitRefused;
      return std::nullopt;
    }
    if (trace->header.complete) return trace;
    if (trace->header.rows > rows) {
      rows = trace->header.rows;
      grown = Clock::now();
    } else if (Clock::now() - grown > std::chrono::duration<double>(timeout_s)) {
      err << "gantryctl identify: the trace of the excitation move stopped at " << rows
          << " cycles without its end within " << timeout_s << " s\n";
      *code = kExitTimeout;
      return std::nullopt;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

bool parse_positive(const std::optional<std::string>& text, const char* what, double& out,
                    std::ostream& err) {
  if (!text) return true;
  char* end = nullptr;
  const double v = std::strtod(text->c_str(), &end);
  if (end == text->c_str() || *end != '\0' || !std::isfinite(v) || v < 0.0) {
    err << "gantryctl identify: " << what << " expects a number >= 0\n";
    return false;
  }
  out = v;
  return true;
}

}  // namespace

Result<TraceModeFit> identify_from_trace_csv(std::string_view csv, const std::string& source,
                                             const std::string& axis, double skip_s,
                                             const ModeFitOptions& options) {
  std::istringstream in{std::string(csv)};
  std::string line;
  std::vector<std::string> header;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    header = split(line);
    break;
  }
  auto column = [&](const std::string& name) -> int {
    const auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : static_cast<int>(it - header.begin());
  };
  const int ct = column("t"), cf = column("flags"), ca = column(axis + "_actual");
  const int cw = column("t_woke");  // absent in a trace of gantryd before format 2
  if (ct < 0 || cf < 0) {
    return Error{ErrorCode::kBadInput,
                 source + ": not a gantryctl trace CSV (no t and flags columns in its header)"};
  }
  if (ca < 0) {
    std::string axes;
    for (const auto& h : header) {
      if (h.size() > 7 && h.ends_with("_actual")) {
        axes += (axes.empty() ? "" : ", ") + h.substr(0, h.size() - 7);
      }
    }
    return Error{ErrorCode::kBadInput,
                 source + ": no column " + axis + "_actual (its axes: " + axes + ")"};
  }
  std::vector<double> t, woke, actual;
  std::vector<unsigned> flags;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    const auto cells = split(line);
    double tv = 0.0, fv = 0.0, av = 0.0, wv = 0.0;
    if (cells.size() != header.size() || !read_cell(cells[ct], tv) || std::isnan(tv) ||
        !read_cell(cells[cf], fv) || std::isnan(fv) || !read_cell(cells[ca], av) ||
        (cw >= 0 && (!read_cell(cells[cw], wv) || std::isnan(wv)))) {
      return Error{ErrorCode::kBadInput, source + ":" + std::to_string(line_no) +
                                             ": not a row of " + std::to_string(header.size()) +
                                             " numbers"};
    }
    t.push_back(tv);
    woke.push_back(cw >= 0 ? wv : tv);
    flags.push_back(static_cast<unsigned>(fv));
    actual.push_back(av);
  }
  // The rows at rest after the job repeat its last setpoint, flags included: the window starts
  // at the first of the trailing run.
  int last = -1;
  for (int i = static_cast<int>(t.size()) - 1; i >= 0 && last < 0; --i) {
    if (flags[static_cast<std::size_t>(i)] & kLastOfJob) last = i;
  }
  while (last > 0 && (flags[static_cast<std::size_t>(last - 1)] & kLastOfJob)) --last;
  if (last < 0) {
    return Error{ErrorCode::kBadInput,
                 source +
                     ": the trace has no last setpoint (the job was still running when it "
                     "was fetched?): the mode is fitted once the axes rest"};
  }
  TraceModeFit out;
  out.timed = cw >= 0;
  const double from = t[static_cast<std::size_t>(last)] + skip_s;
  std::size_t first = static_cast<std::size_t>(last);
  while (first < t.size() && t[first] < from - 1e-9) ++first;
  if (t.size() - first < 2) {
    std::ostringstream os;
    os << source << ": " << t.size() - static_cast<std::size_t>(last) - 1
       << " rows at rest after the last setpoint, none after the " << skip_s
       << " s skipped: keep more ([trace] settle_cycles in gantryd's configuration)";
    return Error{ErrorCode::kBadInput, os.str()};
  }
  // A row's actual is the drive's answer to the next SYNC (docs/trace.md): it was sampled when
  // the loop woke for the next row. Without wake-up times (or after a gap in the rows) the
  // next SYNC is taken one nominal period later; that is all an old trace can say.
  double period = std::numeric_limits<double>::infinity();
  for (std::size_t i = first + 1; i < t.size(); ++i) period = std::min(period, t[i] - t[i - 1]);
  std::vector<double> when, y;
  for (std::size_t i = first; i < t.size(); ++i) {
    if (std::isnan(actual[i])) {
      ++out.filled;
      continue;
    }
    const bool next_sync = i + 1 < t.size() && t[i + 1] - t[i] < 1.5 * period;
    when.push_back(next_sync ? woke[i + 1] : woke[i] + period);
    y.push_back(actual[i]);
  }
  if (y.empty()) {
    return Error{ErrorCode::kBadInput, source + ": no actual position of axis " + axis +
                                           " after the last setpoint (the drive did not report)"};
  }
  if (out.filled * 10 > static_cast<int>(t.size() - first)) {
    return Error{ErrorCode::kBadInput,
                 source +
                     ": more than a tenth of the window's rows lack the actual position of "
                     "axis " +
                     axis};
  }
  auto fit = fit_damped_mode(when, y, options);
  if (!fit) return Error{fit.error().code, source + ": axis " + axis + ": " + fit.error().message};
  out.mode = fit.value();
  out.window_start_s = t[first];
  out.window_s = when.back() - when.front();
  return out;
}

int run_identify(int argc, char** argv, int first, std::ostream& out, std::ostream& err) {
  std::vector<OptionSpec> specs = {
      {"axis", "NAME", "the axis whose mode to fit (x, y, z, a, b, c; required)"},
      {"excite", "",
       "move the axis by --distance first (a jog by distance through --socket), then fit the "
       "trace of that move"},
      {"distance", "MM",
       "with --excite: the move, signed, within the soft limits (default 1; 1 um steps)"},
      {"velocity", "V",
       "with --excite: its velocity cap in mm/s, at most the axis's velocity (default 25)"},
      {"from-trace", "FILE", "fit on a trace written by gantryctl trace (else fetch it)"},
      {"socket", "PATH", "gantryd's local control socket (default /run/gantryd/control)"},
      {"skip", "S",
       "seconds after the last setpoint left out: the servo loop settles (default 0.1)"},
      {"min-hz", "F", "lowest frequency searched (default 0.5)"},
      {"max-hz", "F",
       "highest frequency searched (default 100, at most a quarter of the cycle rate)"},
      {"timeout", "S", "give up after S seconds without data from gantryd (default 5)"},
      config_option(),
      {"help", "", "show this help"},
  };
  auto given = Arguments::parse(specs, argc, argv, first);
  if (!given) {
    err << "gantryctl identify: " << given.error().message << "\n";
    return kExitUsage;
  }
  const Arguments& args = given.value();
  if (args.has("help")) {
    out << format_help(
        "usage: gantryctl identify --axis NAME [--excite [--distance MM] [--velocity V]]\n"
        "                          [--from-trace RUN.csv | --socket PATH]\n\n"
        "Fits the frequency and damping of the lightly damped mode of one axis to the drive's\n"
        "actual positions after the last job came to rest (its trace: gantryctl trace, or\n"
        "fetched from gantryd), and prints them as --suppress-mode values and as the lines of\n"
        "gantryd's configuration (docs/vibration.md). Keep enough rows at rest for a few\n"
        "periods: [trace] settle_cycles.\n"
        "With --excite it makes the move itself: a jog by distance of the axis (as gantryctl\n"
        "jog AXIS V --distance MM, at the axis's full jerk), refused as that is (drives not\n"
        "enabled, axis not homed, a job planned or running, the end beyond a soft limit);\n"
        "then it waits for the trace of the move to end and fits it.\n"
        "Exit code: 0 fitted, 1 refused, no trace or no mode found in it, 2 usage error or an\n"
        "unreadable file, 3 a fault during the move, 4 no answer in time.",
        specs);
    return kExitOk;
  }
  if (!args.positional().empty()) {
    err << "gantryctl identify: unexpected argument '" << args.positional().front() << "'\n";
    return kExitUsage;
  }
  const auto axis = args.get("axis");
  if (!axis) {
    err << "gantryctl identify: --axis NAME is required\n";
    return kExitUsage;
  }
  double skip_s = 0.1, timeout_s = 5.0;
  ModeFitOptions fo;
  if (!parse_positive(args.get("skip"), "--skip", skip_s, err) ||
      !parse_positive(args.get("min-hz"), "--min-hz", fo.min_hz, err) ||
      !parse_positive(args.get("max-hz"), "--max-hz", fo.max_hz, err) ||
      !parse_positive(args.get("timeout"), "--timeout", timeout_s, err)) {
    return kExitUsage;
  }
  const bool excite = args.has("excite");
  if (!excite && (args.has("distance") || args.has("velocity"))) {
    err << "gantryctl identify: --distance and --velocity shape the move of --excite\n";
    return kExitUsage;
  }
  std::string column = *axis;  // the trace's columns are named by the axis
  double distance_mm = kExciteDistanceMm, velocity = kExciteVelocity;
  int axis_number = 0;
  if (excite) {
    if (args.has("from-trace")) {
      err << "gantryctl identify: --excite fits the trace of its own move, not --from-trace\n";
      return kExitUsage;
    }
    auto names = machine_axis_names(args);
    if (!names) {
      err << "gantryctl identify: " << names.error().message << "\n";
      return kExitUsage;
    }
    const auto n = parse_axis(*axis, names.value());
    if (!n) {
      err << "gantryctl identify: unknown axis '" << *axis << "'\n";
      return kExitUsage;
    }
    axis_number = *n;
    column = axis_label(*n, names.value());
    for (const auto& [name, value] :
         {std::pair{"distance", &distance_mm}, {"velocity", &velocity}}) {
      if (auto text = args.get(name)) {
        char* end = nullptr;
        *value = std::strtod(text->c_str(), &end);
        if (end == text->c_str() || *end != '\0') *value = std::nan("");
      }
    }
    if (const std::string problem = jog_distance_problem(distance_mm, velocity, "--velocity");
        !problem.empty()) {
      err << "gantryctl identify: " << problem << "\n";
      return kExitUsage;
    }
  }
  std::string csv, source;
  if (excite) {
    const std::string socket = args.get("socket").value_or("/run/gantryd/control");
    if (int rc = jog_by_distance(socket, timeout_s, axis_number, column, distance_mm, velocity,
                                 "identify", out, err)) {
      return rc;
    }
    int code = kExitOk;
    auto trace = excitation_trace(socket, timeout_s, err, &code);
    if (!trace) return code;
    std::ostringstream ss;
    write_trace_csv(*trace, ss);
    csv = ss.str();
    source = "the trace of the excitation move";
  } else if (auto file = args.get("from-trace")) {
    std::ifstream f(*file);
    if (!f) {
      err << "gantryctl identify: " << *file << ": cannot read the file\n";
      return kExitUsage;
    }
    std::stringstream ss;
    ss << f.rdbuf();
    csv = ss.str();
    source = *file;
  } else {
    int code = kExitOk;
    auto trace = fetch_trace_from(args.get("socket").value_or("/run/gantryd/control"), timeout_s,
                                  "identify", err, &code);
    if (!trace) return code;
    std::ostringstream ss;
    write_trace_csv(*trace, ss);
    csv = ss.str();
    source = "the trace of job " + std::to_string(trace->header.job_id);
  }
  auto fit = identify_from_trace_csv(csv, source, column, skip_s, fo);
  if (!fit) {
    err << "gantryctl identify: " << fit.error().message << "\n";
    if (excite && fit.error().message.find("did not excite") != std::string::npos) {
      err << "gantryctl identify: a move rings no mode at the frequencies where its jerk steps "
             "cancel: run again with another --distance (half of it, or twice), or from the "
             "other end (docs/vibration.md)\n";
    }
    return kExitRefused;
  }
  const ModeFit& m = fit.value().mode;
  std::ostringstream f, z;
  f << std::setprecision(4) << m.frequency_hz;
  z << std::setprecision(3) << m.damping;
  out << "axis " << column << ": mode of " << f.str() << " Hz, damping ratio " << z.str() << "\n"
      << std::setprecision(4) << "  fitted on " << m.samples << " samples, " << fit.value().window_s
      << " s from t = " << fit.value().window_start_s << " s: amplitude " << m.amplitude * 1e3
      << " um, rms misfit " << m.rms_misfit * 1e3 << " um";
  if (fit.value().filled > 0) out << ", " << fit.value().filled << " missing actuals left out";
  if (!fit.value().timed) out << " (a trace without wake-up times: timed by SYNC count)";
  out << "\n\n"
      << "gantryctl plan ... --suppress-mode " << f.str() << "," << z.str() << "\n\n"
      << "gantryd's configuration (docs/configuration.md):\n"
      << "[axes." << column << "]\n"
      << "modes = [{frequency = " << f.str() << ", damping = " << z.str() << "}]\n";
  return kExitOk;
}

}  // namespace gantry::cli
