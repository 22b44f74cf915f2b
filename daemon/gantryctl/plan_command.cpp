#include "plan_command.hpp"

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <new>
#include <sstream>

#include "arguments.hpp"
#include "gantry/config/config.hpp"
#include "gantry/csv.hpp"
#include "gantry/interpolation.hpp"
#include "gantry/job_file.hpp"
#include "gantry/planner.hpp"
#include "gantry/protocol/job_caps.hpp"
#include "gantry/thread_pool.hpp"
#include "input_file.hpp"
#include "plan_output.hpp"

namespace gantry::cli {

namespace {

const std::vector<OptionSpec> kOptions = {
    {"points", "P.csv", "via points: one row per point, one column per axis [mm]"},
    {"job", "JOB.toml",
     "a job file (points, method, per-axis/asymmetric limits, boundary, cycles)"},
    {"method", "M", "434 | 445 | 545 | 5455 | all (default 5455, or the job file's)"},
    {"durations", "T", "segment durations [s]: a file (one per line) or inline 0.5,0.4,..."},
    {"limits", "V,A,J", "plan time-optimally with |v|<=V, |a|<=A, |j|<=J on every axis"},
    {"sample-period", "S", "sample the trajectory every S seconds (with --out)"},
    {"out", "traj.csv", "write the sampled trajectory (with --method all: one file per method)"},
    {"summary", "summary.json", "write the plan's summary as JSON"},
    {"max-evaluations", "N", "optimiser budget in interpolations (default 20000)"},
    {"virtual-points", "K", "insert K extra virtual via points per segment gap (default 0)"},
    {"jerk-ramp", "F",
     "2-3 point moves: jerk ramps of F x the jerk-limited optimum T*, plan <= (1+F) T* "
     "(default 0.005)"},
    {"search", "", "plan 2-3 point moves by the search too (no S-curve construction)"},
    {"windowed", "on|off|auto",
     "cut 5455 / 545 jobs into windows at via points (default auto: where it plans faster)"},
    {"windowed-budget", "N",
     "stop the windowed search of a short job after N evaluations: faster planning, a longer "
     "plan (default 0: until it converges)"},
    {"threads", "N", "threads for the windows of long jobs (default 1)"},
    {"suppress-mode", "F,ZETA[,robust|,band=W]",
     "keep the residual vibration of a mode of F Hz and damping ratio ZETA (every axis) within "
     "--residual-tol after the motion (repeatable; adds to the job file's [[modes]]); robust: "
     "also within --sensitivity-tol to first order when the frequency is 10 % off; band=W: the "
     "residual within --sensitivity-tol across F (1 - W) .. F (1 + W) too (0 < W < 0.5)"},
    {"residual-tol", "MM", "residual vibration allowed with --suppress-mode [mm] (default 0.001)"},
    {"sensitivity-tol", "MM",
     "what a 10 % frequency error may add, to first order, to a robust mode's residual, and the "
     "residual a band mode may leave across its band [mm] (default 0.003)"},
    {"config", "gantryd.toml",
     "take the job caps (max_job_points, max_job_segments, max_job_duration_s) from this "
     "gantryd configuration instead of their defaults"},
    {"quiet", "", "do not print the summary"},
    {"help", "", "show this help"},
};

const char* kUsage =
    "usage: gantryctl plan (--points P.csv | --job JOB.toml) [--method M|all]\n"
    "                      (--durations T | --limits V,A,J | limits in the job file)\n"
    "                      [--sample-period S --out traj.csv] [--summary summary.json]\n\n"
    "Plans a trajectory through the via points. With --durations the segment durations are\n"
    "taken as given; otherwise they are chosen time-optimally under the limits.";

Result<Eigen::MatrixXd> read_points(const std::string& path) {
  auto text = read_file(path);
  if (!text) return text.error();
  auto table = parse_numeric_csv(text.value(), path);
  if (!table) return table.error();
  const auto& rows = table.value().rows;
  Eigen::MatrixXd p(rows.size(), rows.front().size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (std::size_t a = 0; a < rows[i].size(); ++a) {
      if (!std::isfinite(rows[i][a])) {
        return Error{ErrorCode::kBadInput,
                     path + ":" + std::to_string(table.value().line_numbers[i]) + ": column " +
                         std::to_string(a + 1) + " is not a finite number"};
      }
      p(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(a)) = rows[i][a];
    }
  }
  return p;
}

// A file path if such a file exists, else an inline list of numbers.
Result<std::vector<double>> read_durations(const std::string& arg) {
  std::error_code ec;
  if (!std::filesystem::exists(arg, ec)) {
    if (arg.find_first_not_of("0123456789.eE+-, ") == std::string::npos) {
      return parse_number_list(arg, "--durations");
    }
    return Error{ErrorCode::kBadInput, arg + ": cannot open file"};
  }
  auto text = read_file(arg);
  if (!text) return text.error();
  auto table = parse_numeric_csv(text.value(), arg);
  if (!table) return table.error();
  std::vector<double> out;
  const auto& t = table.value();
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    if (t.rows[i].size() != 1) {
      return Error{ErrorCode::kBadInput, arg + ":" + std::to_string(t.line_numbers[i]) +
                                             ": expected one duration per line, found " +
                                             std::to_string(t.rows[i].size())};
    }
    out.push_back(t.rows[i][0]);
  }
  return out;
}

Result<double> parse_positive(const std::string& text, const std::string& what) {
  auto list = parse_number_list(text, what);
  if (!list) return list.error();
  if (list.value().size() != 1 || !(list.value()[0] > 0.0) || !std::isfinite(list.value()[0])) {
    return Error{ErrorCode::kBadInput, what + ": expected one positive number, got '" + text + "'"};
  }
  return list.value()[0];
}

// Page faults of this process so far (minor and major): a page touched for the first time is
// most of what a cold plan costs beyond a warm one (docs/planning.md, "Planning time where the
// user meets it").
long page_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt + u.ru_majflt;
}

// --suppress-mode F,ZETA, F,ZETA,robust or F,ZETA,band=W (docs/vibration.md).
Result<VibrationMode> parse_suppress_mode(const std::string& text) {
  const Error usage{
      ErrorCode::kBadInput,
      "--suppress-mode expects F,ZETA or F,ZETA,robust or F,ZETA,band=W (frequency in "
      "Hz, damping ratio, band a relative half-width within (0, 0.5)), got '" +
          text + "'"};
  VibrationMode mode;
  std::string numbers = text;
  constexpr std::string_view kRobust = ",robust", kBand = ",band=";
  if (text.ends_with(kRobust)) {
    mode.robust = true;
    numbers = text.substr(0, text.size() - kRobust.size());
  } else if (const auto at = text.find(kBand); at != std::string::npos) {
    auto w = parse_number_list(text.substr(at + kBand.size()), "--suppress-mode band");
    if (!w || w.value().size() != 1 || !(w.value()[0] > 0.0 && w.value()[0] < 0.5)) return usage;
    mode.band = w.value()[0];
    numbers = text.substr(0, at);
  }
  auto v = parse_number_list(numbers, "--suppress-mode");
  if (!v || v.value().size() != 2) return usage;
  mode.frequency_hz = v.value()[0];
  mode.damping = v.value()[1];
  return mode;
}

double elapsed_ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

int refuse(std::ostream& err, const Error& e) {
  err << "gantryctl plan: " << e.message << "\n";
  return e.code == ErrorCode::kBadInput ? kExitUsage : kExitRefused;
}

std::string per_method_path(const std::string& path, Method m) {
  const auto dot = path.rfind('.');
  const auto slash = path.rfind('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) {
    return path + "_" + to_string(m);
  }
  return path.substr(0, dot) + "_" + to_string(m) + path.substr(dot);
}

int plan_within_memory(int argc, char** argv, int first, std::ostream& out, std::ostream& err);

}  // namespace

// The planner's boundary: a plan that does not fit in memory is an answer, not an abort.
int run_plan(int argc, char** argv, int first, std::ostream& out, std::ostream& err) {
  try {
    return plan_within_memory(argc, argv, first, out, err);
  } catch (const std::bad_alloc&) {
    err << "gantryctl plan: out of memory while planning or writing the result; make the job "
           "smaller (fewer via points or repetitions)\n";
    return kExitRefused;
  }
}

namespace {

int plan_within_memory(int argc, char** argv, int first, std::ostream& out, std::ostream& err) {
  auto given = Arguments::parse(kOptions, argc, argv, first);
  if (!given) {
    err << "gantryctl plan: " << given.error().message << "\n";
    return kExitUsage;
  }
  const Arguments& args = given.value();
  if (args.has("help")) {
    out << format_help(kUsage, kOptions);
    return kExitOk;
  }
  if (!args.positional().empty()) {
    err << "gantryctl plan: unexpected argument '" << args.positional().front() << "'\n";
    return kExitUsage;
  }

  // The job: from a job file, or from --points; command-line options override the file.
  Job job;
  if (auto path = args.get("job")) {
    auto text = read_file(*path);
    if (!text) return refuse(err, text.error());
    auto parsed = parse_job_file(text.value(), *path);
    if (!parsed) return refuse(err, parsed.error());
    job = std::move(parsed).value();
    if (args.has("points")) {
      err << "gantryctl plan: give --points or --job, not both\n";
      return kExitUsage;
    }
  } else if (auto points = args.get("points")) {
    auto p = read_points(*points);
    if (!p) return refuse(err, p.error());
    job.request.via_points = p.value();
  } else {
    err << "gantryctl plan: --points P.csv or --job JOB.toml is required (see --help)\n";
    return kExitUsage;
  }
  const int axes = static_cast<int>(job.request.via_points.cols());

  std::vector<Method> methods = {job.request.method};
  if (auto m = args.get("method")) {
    if (*m == "all") {
      methods.assign(std::begin(kAllMethods), std::end(kAllMethods));
    } else if (auto parsed = parse_method(*m)) {
      methods = {*parsed};
    } else {
      err << "gantryctl plan: unknown method '" << *m << "' (434, 445, 545, 5455 or all)\n";
      return kExitUsage;
    }
  }
  if (auto d = args.get("durations")) {
    auto t = read_durations(*d);
    if (!t) return refuse(err, t.error());
    job.durations = t.value();
  }
  if (auto l = args.get("limits")) {
    auto v = parse_number_list(*l, "--limits");
    if (!v) return refuse(err, v.error());
    if (v.value().size() != 3) {
      err << "gantryctl plan: --limits expects V,A,J (three positive numbers), got '" << *l
          << "'\n";
      return kExitUsage;
    }
    job.request.limits = Limits::symmetric(axes, v.value()[0], v.value()[1], v.value()[2]);
    job.has_limits = true;
  }
  if (auto n = args.get("max-evaluations")) {
    auto v = parse_positive(*n, "--max-evaluations");
    if (!v) return refuse(err, v.error());
    job.request.options.max_evaluations = static_cast<int>(v.value());
  }
  if (auto n = args.get("virtual-points")) {
    auto v = parse_number_list(*n, "--virtual-points");
    if (!v || v.value().size() != 1 || v.value()[0] < 0) {
      err << "gantryctl plan: --virtual-points expects a whole number >= 0\n";
      return kExitUsage;
    }
    job.request.options.extra_virtual_points = static_cast<int>(v.value()[0]);
  }
  if (auto f = args.get("jerk-ramp")) {
    auto v = parse_positive(*f, "--jerk-ramp");
    if (!v) return refuse(err, v.error());
    job.request.options.jerk_ramp = v.value();
  }
  if (args.has("search")) job.request.options.point_to_point = false;
  if (auto w = args.get("windowed")) {
    auto mode = parse_windowing(*w);
    if (!mode) {
      err << "gantryctl plan: --windowed expects on, off or auto, got '" << *w << "'\n";
      return kExitUsage;
    }
    job.request.options.windowing = *mode;
  }
  if (auto n = args.get("windowed-budget")) {
    auto v = parse_number_list(*n, "--windowed-budget");
    if (!v || v.value().size() != 1 || v.value()[0] < 0 || v.value()[0] > kMaxWindowedBudget ||
        v.value()[0] != std::floor(v.value()[0])) {
      err << "gantryctl plan: --windowed-budget expects a whole number from 0 to 1000000\n";
      return kExitUsage;
    }
    job.request.options.max_windowed_refine_evaluations = static_cast<int>(v.value()[0]);
  }
  for (const std::string& text : args.get_all("suppress-mode")) {
    auto mode = parse_suppress_mode(text);
    if (!mode) {
      err << "gantryctl plan: " << mode.error().message << "\n";
      return kExitUsage;
    }
    job.request.options.suppress_modes.push_back(std::move(mode.value()));
  }
  if (auto t = args.get("residual-tol")) {
    auto v = parse_positive(*t, "--residual-tol");
    if (!v) return refuse(err, v.error());
    job.request.options.residual_tolerance = v.value();
  }
  if (auto t = args.get("sensitivity-tol")) {
    auto v = parse_positive(*t, "--sensitivity-tol");
    if (!v) return refuse(err, v.error());
    job.request.options.sensitivity_tolerance = v.value();
  }
  std::unique_ptr<ThreadPool> pool;
  if (auto n = args.get("threads")) {
    auto v = parse_number_list(*n, "--threads");
    if (!v || v.value().size() != 1 || v.value()[0] < 1 || v.value()[0] > 64 ||
        v.value()[0] != std::floor(v.value()[0])) {
      err << "gantryctl plan: --threads expects a whole number from 1 to 64\n";
      return kExitUsage;
    }
    if (v.value()[0] > 1) {
      pool = std::make_unique<ThreadPool>(static_cast<int>(v.value()[0]));
      job.request.options.executor = pool.get();
    }
  }
  double period = 0.0;
  if (auto s = args.get("sample-period")) {
    auto v = parse_positive(*s, "--sample-period");
    if (!v) return refuse(err, v.error());
    period = v.value();
  }
  if (args.has("out") && period <= 0.0) {
    err << "gantryctl plan: --out needs --sample-period S\n";
    return kExitUsage;
  }
  if (job.durations.empty() && !job.has_limits) {
    err << "gantryctl plan: give --durations (timing as given) or --limits V,A,J (time-optimal)\n";
    return kExitUsage;
  }

  // Refusals of the job itself name where the job came from.
  const std::string job_source = args.get("job") ? *args.get("job") : *args.get("points");
  auto refuse_job = [&](const Error& e) {
    return refuse(err, Error{e.code, job_source + ": " + e.message});
  };

  // The caps gantryd applies: a job it would refuse for its size is refused here too, before
  // the planner lays it out.
  daemon::protocol::JobCaps caps;
  if (auto path = args.get("config")) {
    auto text = read_file(*path);
    if (!text) return refuse(err, text.error());
    auto loaded = daemon::config::parse_config(text.value(), *path);
    if (!loaded) return refuse(err, loaded.error());
    caps = loaded.value().config.machine().caps;
  }
  if (auto v = daemon::protocol::check_job_caps(job.request, caps)) {
    return refuse_job(Error{ErrorCode::kInfeasible, v->message});
  }

  std::vector<PlanReport> reports;
  for (Method m : methods) {
    PlanReport r;
    r.method = m;
    r.via_points = static_cast<int>(job.request.via_points.rows());
    const long faults0 = page_faults();
    const auto t0 = std::chrono::steady_clock::now();
    if (!job.durations.empty()) {
      InterpolationInput in{m, job.request.via_points, job.durations, job.request.start,
                            job.request.end};
      auto traj = interpolate(in);
      r.planning_ms = elapsed_ms(t0);
      r.planning_page_faults = page_faults() - faults0;
      if (!traj) return refuse_job(traj.error());
      r.trajectory = std::move(traj).value();
      r.durations = job.durations;
      if (job.has_limits) {
        // Given timing with limits: report, do not hide, a plan that breaks them.
        if (Status s = check_limits(r.trajectory, job.request.limits); !s) {
          err << "gantryctl plan: warning: method " << to_string(m)
              << " with the given durations exceeds the limits: " << s.message() << "\n";
        }
      }
    } else {
      PlanRequest req = job.request;
      req.method = m;
      auto plan = plan_time_optimal(req);
      r.planning_ms = elapsed_ms(t0);
      r.planning_page_faults = page_faults() - faults0;
      if (!plan) return refuse_job(plan.error());
      r.trajectory = std::move(plan.value().trajectory);
      r.durations = plan.value().durations;
      r.optimised = true;
      r.virtual_points = plan.value().virtual_points;
      r.evaluations = plan.value().evaluations;
      r.budget_exhausted = plan.value().budget_exhausted;
      r.source = plan.value().source;
      r.jerk_limited_optimum = plan.value().jerk_limited_optimum;
      r.mode = planning_mode(plan.value());
      r.windows = plan.value().windows;
      r.residuals = plan.value().residuals;
      r.time_optimal_duration = plan.value().time_optimal_duration;
    }
    if (auto v = daemon::protocol::check_planned_duration(r.trajectory.duration(), caps)) {
      return refuse_job(Error{ErrorCode::kInfeasible, v->message});
    }
    r.metrics = compute_metrics(r.trajectory);
    reports.push_back(std::move(r));
  }

  if (auto path = args.get("out")) {
    for (const auto& r : reports) {
      const std::string p = reports.size() > 1 ? per_method_path(*path, r.method) : *path;
      if (Status s = write_trajectory_csv(r.trajectory, period, p); !s)
        return refuse(err, s.error());
    }
  }
  if (auto path = args.get("summary")) {
    if (Status s = write_summary_json(reports, *path); !s) return refuse(err, s.error());
  }
  if (!args.has("quiet")) {
    if (reports.size() > 1) {
      print_comparison(reports, out);
    } else {
      print_summary(reports.front(), out);
    }
  }
  return kExitOk;
}

}  // namespace

}  // namespace gantry::cli
