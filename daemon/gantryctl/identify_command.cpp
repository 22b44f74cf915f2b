#include "identify_command.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <vector>

#include "arguments.hpp"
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

constexpr unsigned kLastOfJob = 2;  // the trace's `flags`: the axes rest afterwards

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
      {"from-trace", "FILE", "fit on a trace written by gantryctl trace (else fetch it)"},
      {"socket", "PATH", "gantryd's local control socket (default /run/gantryd/control)"},
      {"skip", "S",
       "seconds after the last setpoint left out: the servo loop settles (default 0.1)"},
      {"min-hz", "F", "lowest frequency searched (default 0.5)"},
      {"max-hz", "F",
       "highest frequency searched (default 100, at most a quarter of the cycle rate)"},
      {"timeout", "S", "give up after S seconds without data from gantryd (default 5)"},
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
        "usage: gantryctl identify --axis NAME [--from-trace RUN.csv | --socket PATH]\n\n"
        "Fits the frequency and damping of the lightly damped mode of one axis to the drive's\n"
        "actual positions after the last job came to rest (its trace: gantryctl trace, or\n"
        "fetched from gantryd), and prints them as --suppress-mode values and as the lines of\n"
        "gantryd's configuration (docs/vibration.md). Keep enough rows at rest for a few\n"
        "periods: [trace] settle_cycles.\n"
        "Exit code: 0 fitted, 1 no trace or no mode found in it, 2 usage error or an\n"
        "unreadable file, 4 no answer in time.",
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
  std::string csv, source;
  if (auto file = args.get("from-trace")) {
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
  auto fit = identify_from_trace_csv(csv, source, *axis, skip_s, fo);
  if (!fit) {
    err << "gantryctl identify: " << fit.error().message << "\n";
    return kExitRefused;
  }
  const ModeFit& m = fit.value().mode;
  std::ostringstream f, z;
  f << std::setprecision(4) << m.frequency_hz;
  z << std::setprecision(3) << m.damping;
  out << "axis " << *axis << ": mode of " << f.str() << " Hz, damping ratio " << z.str() << "\n"
      << std::setprecision(4) << "  fitted on " << m.samples << " samples, " << fit.value().window_s
      << " s from t = " << fit.value().window_start_s << " s: amplitude " << m.amplitude * 1e3
      << " um, rms misfit " << m.rms_misfit * 1e3 << " um";
  if (fit.value().filled > 0) out << ", " << fit.value().filled << " missing actuals left out";
  if (!fit.value().timed) out << " (a trace without wake-up times: timed by SYNC count)";
  out << "\n\n"
      << "gantryctl plan ... --suppress-mode " << f.str() << "," << z.str() << "\n\n"
      << "gantryd's configuration (docs/configuration.md):\n"
      << "[axes." << *axis << "]\n"
      << "modes = [{frequency = " << f.str() << ", damping = " << z.str() << "}]\n";
  return kExitOk;
}

}  // namespace gantry::cli
