// gantryctl plan, driven exactly as a user drives it: files in, files and exit code out.

#include "plan_command.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "alloc_counter.hpp"
#include "gantry/csv.hpp"
#include "gantry/job_file.hpp"
#include "gantry/sampling.hpp"

namespace gantry::cli {
namespace {

namespace fs = std::filesystem;

class PlanCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("gantryctl_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) {
    const auto p = (dir_ / name).string();
    std::ofstream(p) << text;
    return p;
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  int run(std::vector<std::string> args) {
    args.insert(args.begin(), {"gantryctl", "plan"});
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    out_.str("");
    err_.str("");
    return run_plan(static_cast<int>(argv.size()), argv.data(), 2, out_, err_);
  }

  fs::path dir_;
  std::ostringstream out_, err_;
};

const char* kPoints =
    "# test job\n"
    "x,y,z\n"
    "0,0,0\n"
    "0,0,50\n"
    "120,80,90\n"
    "250,160,50\n"
    "250,160,0\n";

TEST_F(PlanCommand, GivenDurationsWritesTrajectoryAndSummary) {
  const auto p = write("P.csv", kPoints);
  const auto t = write("T.csv", "0.4\n0.7\n# comment\n0.7\n0.4\n");
  ASSERT_EQ(run({"--points", p, "--method", "5455", "--durations", t, "--sample-period", "0.001",
                 "--out", path("traj.csv"), "--summary", path("s.json")}),
            kExitOk)
      << err_.str();
  std::ifstream traj(path("traj.csv"));
  std::string header;
  std::getline(traj, header);
  EXPECT_EQ(header, "t,x_p,x_v,x_a,x_j,y_p,y_v,y_a,y_j,z_p,z_v,z_a,z_j");
  std::stringstream rest;
  rest << traj.rdbuf();
  auto table = parse_numeric_csv(rest.str(), "traj.csv");
  ASSERT_TRUE(table);
  const auto& rows = table.value().rows;
  EXPECT_EQ(rows.size(), sample_count(2.2, 0.001));
  EXPECT_EQ(rows.front()[0], 0.0);
  EXPECT_EQ(rows.back()[0], 2.2);            // last row at exactly the end time
  EXPECT_NEAR(rows.back()[1], 250.0, 1e-9);  // and at the last via point
  EXPECT_NEAR(rows.back()[9], 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(rows[1][0], 0.001);

  std::ifstream sj(path("s.json"));
  const auto j = nlohmann::json::parse(sj);
  EXPECT_EQ(j["method"], "5455");
  EXPECT_EQ(j["durations"].size(), 4u);
  EXPECT_DOUBLE_EQ(j["total_time"].get<double>(), 2.2);
  EXPECT_EQ(j["peak_velocity"].size(), 3u);
  EXPECT_EQ(j["peak_acceleration"].size(), 3u);
  EXPECT_EQ(j["peak_jerk"].size(), 3u);
  EXPECT_GT(j["jerk_integral"].get<double>(), 0.0);
  EXPECT_GE(j["planning_ms"].get<double>(), 0.0);
  EXPECT_EQ(j["virtual_points"], 0);
}

TEST_F(PlanCommand, InlineDurationsAndAllMethodsTable) {
  const auto p = write("P.csv", kPoints);
  ASSERT_EQ(run({"--points", p, "--method", "all", "--durations", "0.4,0.7,0.7,0.4"}), kExitOk)
      << err_.str();
  for (const char* m : {"| 434 |", "| 445 |", "| 545 |", "| 5455 |"}) {
    EXPECT_NE(out_.str().find(m), std::string::npos) << out_.str();
  }
}

TEST_F(PlanCommand, TimeOptimalWithLimitsStaysWithinThem) {
  const auto p = write("P.csv", kPoints);
  ASSERT_EQ(run({"--points", p, "--method", "545", "--limits", "225,2400,2400", "--summary",
                 path("s.json")}),
            kExitOk)
      << err_.str();
  std::ifstream sj(path("s.json"));
  const auto j = nlohmann::json::parse(sj);
  EXPECT_TRUE(j["optimised"].get<bool>());
  EXPECT_GT(j["evaluations"].get<int>(), 0);
  for (double v : j["peak_velocity"]) EXPECT_LE(v, 225.0 * (1 + 1e-9));
  for (double a : j["peak_acceleration"]) EXPECT_LE(a, 2400.0 * (1 + 1e-9));
  double jmax = 0;
  for (double x : j["peak_jerk"]) {
    EXPECT_LE(x, 2400.0 * (1 + 1e-9));
    jmax = std::max(jmax, x);
  }
  EXPECT_GT(jmax, 2400.0 * 0.99);  // time-optimal: some limit is active
}

// --windowed on / off / auto: the summary says which mode ran and how many windows; forced on
// a job it cannot window, it refuses with the reason; a bad value is a usage error.
TEST_F(PlanCommand, WindowedModeInSummary) {
  std::string points = "x,y,z\n";
  for (int i = 0; i < 40; ++i) {
    points += std::to_string(300 + 150 * std::cos(0.2 * i)) + "," +
              std::to_string(200 + 150 * std::sin(0.2 * i)) + "," + std::to_string(50 + i) + "\n";
  }
  const auto p = write("P.csv", points);
  struct Mode {
    const char* arg;
    const char* mode;
  };
  double times[2] = {0, 0};
  int i = 0;
  for (const Mode& m : {Mode{"on", "windowed"}, Mode{"off", "global"}}) {
    ASSERT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--windowed", m.arg, "--threads",
                   "2", "--summary", path("s.json")}),
              kExitOk)
        << err_.str();
    std::ifstream sj(path("s.json"));
    const auto j = nlohmann::json::parse(sj);
    EXPECT_EQ(j["mode"].get<std::string>(), m.mode);
    EXPECT_EQ(j["windows"].get<int>(), std::string(m.arg) == "on" ? 10 : 1);  // 39 = 9 x 4 + 3
    for (double v : j["peak_velocity"]) EXPECT_LE(v, 225.0 * (1 + 1e-9));
    times[i++] = j["total_time"].get<double>();
    if (std::string(m.arg) == "on") {
      EXPECT_NE(out_.str().find("windowed (10 windows)"), std::string::npos) << out_.str();
    }
  }
  EXPECT_LT(times[0], times[1]);  // 39 segments: windowed is far faster
  EXPECT_EQ(
      run({"--points", p, "--limits", "225,2400,2400", "--method", "434", "--windowed", "on"}),
      kExitUsage);
  EXPECT_NE(err_.str().find("windowed planning needs a method"), std::string::npos) << err_.str();
  EXPECT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--windowed", "maybe"}), kExitUsage);
  EXPECT_NE(err_.str().find("--windowed expects on, off or auto"), std::string::npos);
  EXPECT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--threads", "0"}), kExitUsage);
}

// --windowed-budget N: kAuto's windowed search of a short job stops after N evaluations; the
// summary says the budget ran out and the plan is within the limits, at least as long as the
// converged one, for fewer evaluations; a negative or fractional N is a usage error.
TEST_F(PlanCommand, WindowedBudgetInSummary) {
  const auto p = write("P.csv", std::string("x,y,z\n") +
                                    "0,0,0\n60,0,40\n120,40,40\n200,40,0\n260,120,0\n"
                                    "320,120,60\n400,200,60\n460,200,0\n");
  double times[2] = {0, 0};
  int evaluations[2] = {0, 0};
  int i = 0;
  for (const char* budget : {"0", "10"}) {
    ASSERT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--windowed", "on",
                   "--windowed-budget", budget, "--summary", path("s.json")}),
              kExitOk)
        << err_.str();
    std::ifstream sj(path("s.json"));
    const auto j = nlohmann::json::parse(sj);
    EXPECT_EQ(j["mode"].get<std::string>(), "windowed");
    EXPECT_EQ(j["budget_exhausted"].get<bool>(), std::string(budget) != "0") << budget;
    for (double v : j["peak_velocity"]) EXPECT_LE(v, 225.0 * (1 + 1e-9));
    for (double a : j["peak_acceleration"]) EXPECT_LE(a, 2400.0 * (1 + 1e-9));
    for (double x : j["peak_jerk"]) EXPECT_LE(x, 2400.0 * (1 + 1e-9));
    times[i] = j["total_time"].get<double>();
    evaluations[i++] = j["evaluations"].get<int>();
  }
  EXPECT_GE(times[1], times[0]);
  EXPECT_LT(evaluations[1], evaluations[0]);
  for (const char* bad : {"-1", "2.5", "x"}) {
    EXPECT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--windowed-budget", bad}),
              kExitUsage)
        << bad;
    EXPECT_NE(err_.str().find("--windowed-budget expects a whole number"), std::string::npos)
        << err_.str();
  }
}

// --suppress-mode (repeatable) and a job file's [[modes]]: the summary gives every predicted
// residual within the tolerance and the price against the time-optimal plan; a malformed value
// is a usage error.
TEST_F(PlanCommand, SuppressModeInSummary) {
  const auto p = write("P.csv", kPoints);
  ASSERT_EQ(
      run({"--points", p, "--limits", "225,2400,2400", "--suppress-mode", "4,0.02",
           "--suppress-mode", "7.5,0.05", "--residual-tol", "0.002", "--summary", path("s.json")}),
      kExitOk)
      << err_.str();
  std::ifstream sj(path("s.json"));
  const auto j = nlohmann::json::parse(sj);
  ASSERT_EQ(j["residuals"].size(), 6u);  // 2 modes x 3 axes
  for (const auto& r : j["residuals"]) EXPECT_LE(r["residual_mm"].get<double>(), 0.002);
  EXPECT_EQ(j["residuals"][3]["frequency_hz"].get<double>(), 7.5);
  EXPECT_EQ(j["residuals"][3]["axis"].get<std::string>(), "x");
  if (!j["suppression_ratio"].is_null()) {
    EXPECT_GE(j["suppression_ratio"].get<double>(), 1.0);
  }
  for (double v : j["peak_velocity"]) EXPECT_LE(v, 225.0 * (1 + 1e-9));
  EXPECT_NE(out_.str().find("residual 7.5 Hz, damping 0.05, axis z"), std::string::npos)
      << out_.str();

  const auto job = write("job.toml",
                         "points = [[0, 0, 0], [0, 0, 50], [120, 80, 90], [250, 160, 50]]\n"
                         "[limits]\nvelocity = 225\nacceleration = 2400\njerk = 2400\n"
                         "[options]\nresidual_tolerance = 0.0005\n"
                         "[[modes]]\nfrequency = 5\ndamping = 0.03\naxes = [\"x\", \"z\"]\n");
  ASSERT_EQ(run({"--job", job, "--summary", path("j.json")}), kExitOk) << err_.str();
  std::ifstream jj(path("j.json"));
  const auto k = nlohmann::json::parse(jj);
  ASSERT_EQ(k["residuals"].size(), 2u);
  EXPECT_EQ(k["residuals"][1]["axis"].get<std::string>(), "z");
  for (const auto& r : k["residuals"]) EXPECT_LE(r["residual_mm"].get<double>(), 0.0005);

  EXPECT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--suppress-mode", "4"}), kExitUsage);
  EXPECT_NE(err_.str().find("--suppress-mode expects F,ZETA"), std::string::npos) << err_.str();
  EXPECT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--suppress-mode", "4,1.2"}),
            kExitUsage);
  EXPECT_NE(err_.str().find("damping ratio must be within [0, 1)"), std::string::npos)
      << err_.str();
}

// The band variant: F,ZETA,band=W on the command line, band = W in [[modes]]; the summary's
// band_residual_mm within the sensitivity tolerance, and a band out of range refused.
TEST_F(PlanCommand, BandSuppressMode) {
  const auto p = write("P.csv", kPoints);
  ASSERT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--suppress-mode", "4,0.02,band=0.1",
                 "--summary", path("s.json")}),
            kExitOk)
      << err_.str();
  std::ifstream sj(path("s.json"));
  const auto j = nlohmann::json::parse(sj);
  ASSERT_EQ(j["residuals"].size(), 3u);
  for (const auto& r : j["residuals"]) {
    EXPECT_LE(r["residual_mm"].get<double>(), 0.001);
    EXPECT_GT(r["band_residual_mm"].get<double>(), 0.0);
    EXPECT_LE(r["band_residual_mm"].get<double>(), 0.003);
  }
  const auto job = write("job.toml",
                         "points = [[0, 0, 0], [0, 0, 50], [120, 80, 90], [250, 160, 50]]\n"
                         "[limits]\nvelocity = 225\nacceleration = 2400\njerk = 2400\n"
                         "[[modes]]\nfrequency = 5\ndamping = 0.03\nband = 0.1\n");
  ASSERT_EQ(run({"--job", job, "--summary", path("j.json")}), kExitOk) << err_.str();
  std::ifstream jj(path("j.json"));
  const auto k = nlohmann::json::parse(jj);
  for (const auto& r : k["residuals"]) EXPECT_LE(r["band_residual_mm"].get<double>(), 0.003);

  for (const char* bad : {"4,0.02,band=0.5", "4,0.02,band=0", "4,0.02,band=x", "4,0.02,band="}) {
    EXPECT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--suppress-mode", bad}), kExitUsage)
        << bad;
    EXPECT_NE(err_.str().find("F,ZETA,band=W"), std::string::npos) << err_.str();
  }
}

// The robust variant: F,ZETA,robust on the command line, robust = true in [[modes]], and its
// tolerance; every sensitivity within it in the summary.
TEST_F(PlanCommand, RobustSuppressMode) {
  const auto p = write("P.csv", kPoints);
  ASSERT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--suppress-mode", "4,0.02,robust",
                 "--sensitivity-tol", "0.005", "--summary", path("s.json")}),
            kExitOk)
      << err_.str();
  std::ifstream sj(path("s.json"));
  const auto j = nlohmann::json::parse(sj);
  ASSERT_EQ(j["residuals"].size(), 3u);
  for (const auto& r : j["residuals"]) {
    EXPECT_LE(r["residual_mm"].get<double>(), 0.001);
    EXPECT_LE(r["sensitivity_mm"].get<double>(), 0.005);
  }
  const auto job = write("job.toml",
                         "points = [[0, 0, 0], [0, 0, 50], [120, 80, 90], [250, 160, 50]]\n"
                         "[limits]\nvelocity = 225\nacceleration = 2400\njerk = 2400\n"
                         "[options]\nsensitivity_tolerance = 0.005\n"
                         "[[modes]]\nfrequency = 5\ndamping = 0.03\nrobust = true\n");
  ASSERT_EQ(run({"--job", job, "--summary", path("j.json")}), kExitOk) << err_.str();
  std::ifstream jj(path("j.json"));
  const auto k = nlohmann::json::parse(jj);
  for (const auto& r : k["residuals"]) EXPECT_LE(r["sensitivity_mm"].get<double>(), 0.005);

  EXPECT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--suppress-mode", "4,0.02,sturdy"}),
            kExitUsage);
  EXPECT_NE(err_.str().find("--suppress-mode expects F,ZETA or F,ZETA,robust"), std::string::npos)
      << err_.str();
  const auto bad = write("bad.toml",
                         "points = [[0, 0, 0], [0, 0, 50], [120, 80, 90], [250, 160, 50]]\n"
                         "[[modes]]\nfrequency = 5\ndamping = 0.03\nrobust = \"yes\"\n");
  EXPECT_NE(run({"--job", bad}), kExitOk);
  EXPECT_NE(err_.str().find("modes[0].robust: must be true or false"), std::string::npos)
      << err_.str();
}

// Bad input: one line naming the file, the line and the problem; a non-zero exit.
void expect_one_line(const std::string& err, const std::string& fragment) {
  EXPECT_NE(err.find(fragment), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

// A 2-point rest-to-rest move takes the S-curve construction by default; its summary says so
// and gives the price of continuous jerk against the jerk-limited optimum (Ruckig's time for
// this move, PEERS.md: 1.945706 s).
TEST_F(PlanCommand, PointToPointMoveSummary) {
  const auto p = write("P.csv", "x,y,z\n0,0,0\n300,200,100\n");
  ASSERT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--summary", path("s.json"),
                 "--sample-period", "0.001", "--out", path("traj.csv")}),
            kExitOk)
      << err_.str();
  std::ifstream sj(path("s.json"));
  const auto j = nlohmann::json::parse(sj);
  EXPECT_EQ(j["planner"], "point_to_point");
  EXPECT_NEAR(j["jerk_limited_optimum"].get<double>(), 1.945706, 1e-6);
  EXPECT_NEAR(j["optimum_ratio"].get<double>(), 1.005, 1e-6);
  EXPECT_NEAR(j["total_time"].get<double>(), 1.005 * 1.945706, 1e-5);
  EXPECT_GT(j["virtual_points"].get<int>(), 0);
  EXPECT_EQ(j["evaluations"], 0);
  EXPECT_NE(out_.str().find("jerk-limited opt. 1.945706 s"), std::string::npos) << out_.str();
  EXPECT_NE(out_.str().find("this plan 1.0050 x"), std::string::npos) << out_.str();
  EXPECT_NE(out_.str().find("(point_to_point)"), std::string::npos) << out_.str();

  // The sampled setpoints: at rest with zero jerk at both ends, exactly at the target at the
  // end, and the jerk never steps between samples by more than a ramp allows (from +J to -J
  // in one ramp at the steepest: a slope of 2 J / ramp).
  std::ifstream traj(path("traj.csv"));
  std::string header;
  std::getline(traj, header);
  std::stringstream rest;
  rest << traj.rdbuf();
  auto table = parse_numeric_csv(rest.str(), "traj.csv");
  ASSERT_TRUE(table);
  const auto& rows = table.value().rows;
  const double ramp = 0.005 * 1.945706;  // [s]
  for (int axis = 0; axis < 3; ++axis) {
    const int jc = 4 + 4 * axis;
    EXPECT_NEAR(rows.front()[jc], 0.0, 1e-6);
    EXPECT_NEAR(rows.back()[jc], 0.0, 1e-6);
    EXPECT_NEAR(rows.back()[jc - 2], 0.0, 1e-9);  // velocity
    for (std::size_t i = 1; i < rows.size(); ++i) {
      const double dt = rows[i][0] - rows[i - 1][0];
      EXPECT_LE(std::fabs(rows[i][jc] - rows[i - 1][jc]), 2 * 2400.0 * dt / ramp * (1 + 1e-6))
          << "axis " << axis << " row " << i;
    }
  }
  EXPECT_NEAR(rows.back()[1], 300.0, 1e-9);
  EXPECT_NEAR(rows.back()[5], 200.0, 1e-9);
  EXPECT_NEAR(rows.back()[9], 100.0, 1e-9);
}

TEST_F(PlanCommand, PointToPointRampAndSearch) {
  const auto p = write("P.csv", "x,y\n0,0\n50,0\n");
  ASSERT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--jerk-ramp", "0.02", "--summary",
                 path("ramp.json"), "--quiet"}),
            kExitOk)
      << err_.str();
  ASSERT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--search", "--summary",
                 path("search.json"), "--quiet"}),
            kExitOk)
      << err_.str();
  std::ifstream a(path("ramp.json")), b(path("search.json"));
  const auto ramp = nlohmann::json::parse(a), search = nlohmann::json::parse(b);
  EXPECT_NEAR(ramp["optimum_ratio"].get<double>(), 1.02, 1e-6);
  EXPECT_EQ(search["planner"], "search");
  EXPECT_TRUE(search["optimum_ratio"].is_null());
  EXPECT_GT(search["evaluations"].get<int>(), 0);
  // The search with its minimum of virtual via points is slower (1.11x for this move).
  EXPECT_GT(search["total_time"].get<double>(), ramp["total_time"].get<double>());
  EXPECT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--jerk-ramp", "0.3"}), kExitUsage);
  expect_one_line(err_.str(), "jerk_ramp must be within (0, 0.25], got 0.3");
  EXPECT_EQ(run({"--points", p, "--limits", "225,2400,2400", "--jerk-ramp", "0"}), kExitUsage);
  expect_one_line(err_.str(), "--jerk-ramp: expected one positive number");
}

TEST_F(PlanCommand, MissingFile) {
  EXPECT_EQ(run({"--points", path("nope.csv"), "--durations", "1"}), kExitUsage);
  expect_one_line(err_.str(), "nope.csv: cannot open file");
}

TEST_F(PlanCommand, RaggedCsv) {
  const auto p = write("P.csv", "0,0,0\n1,2,3\n4,5\n");
  EXPECT_EQ(run({"--points", p, "--durations", "1,1"}), kExitUsage);
  expect_one_line(err_.str(), "P.csv:3: expected 3 columns, found 2");
}

TEST_F(PlanCommand, NonNumericCell) {
  const auto p = write("P.csv", "x,y,z\n0,0,0\n1,2O,3\n");
  EXPECT_EQ(run({"--points", p, "--durations", "1"}), kExitUsage);
  expect_one_line(err_.str(), "P.csv:3: column 2 '2O' is not a number");
}

TEST_F(PlanCommand, TooFewPoints) {
  const auto p = write("P.csv", "0,0,0\n1,2,3\n4,5,6\n");
  EXPECT_EQ(run({"--points", p, "--method", "5455", "--durations", "1,1"}), kExitRefused);
  expect_one_line(err_.str(), "P.csv: method 5455 needs at least 4 via points, the job has 3");
}

TEST_F(PlanCommand, BadDurationsFileAndCount) {
  const auto p = write("P.csv", kPoints);
  const auto t = write("T.csv", "0.5\n0.5,0.2\n");
  EXPECT_EQ(run({"--points", p, "--durations", t}), kExitUsage);
  expect_one_line(err_.str(), "T.csv:2: expected 1 columns, found 2");
  EXPECT_EQ(run({"--points", p, "--durations", "0.5,-1,0.5,0.5"}), kExitRefused);
  expect_one_line(err_.str(), "duration 2 (via point 2 to 3)");
}

TEST_F(PlanCommand, UsageErrors) {
  const auto p = write("P.csv", kPoints);
  EXPECT_EQ(run({"--points", p}), kExitUsage);
  expect_one_line(err_.str(), "--durations");
  EXPECT_EQ(run({"--points", p, "--durations", "1,1,1,1", "--method", "4545"}), kExitUsage);
  expect_one_line(err_.str(), "unknown method '4545'");
  EXPECT_EQ(run({"--points", p, "--durations", "1,1,1,1", "--bogus"}), kExitUsage);
  expect_one_line(err_.str(), "unknown option --bogus");
  EXPECT_EQ(run({"--points", p, "--durations", "1,1,1,1", "--out", path("x.csv")}), kExitUsage);
  expect_one_line(err_.str(), "--out needs --sample-period");
  EXPECT_EQ(run({"--help"}), kExitOk);
  EXPECT_NE(out_.str().find("--sample-period"), std::string::npos);
}

// A cyclic job file through `points` via points on a circle (the last equal to the first).
std::string cyclic_job(int points, int repetitions) {
  std::string t = "method = \"5455\"\npoints = [\n";
  for (int i = 0; i < points; ++i) {
    const double a = 2 * M_PI * (i % (points - 1)) / (points - 1);
    t += "  [" + std::to_string(200 + 150 * std::cos(a)) + ", " +
         std::to_string(150 + 100 * std::sin(a)) + ", 50.0],\n";
  }
  t += "]\n[limits]\nvelocity = 225\nacceleration = 2400\njerk = 2400\n";
  return t + "[cycle]\nrepetitions = " + std::to_string(repetitions) + "\n";
}

TEST_F(PlanCommand, AJobTooBigToHoldIsRefusedBeforePlanning) {
  // The issue's job: 1000 via points x 100000 repetitions. Planning laid out 10^8 segments and
  // aborted on std::bad_alloc at 2.3 GB; now it is refused with gantryd's own cap and message.
  const auto job = write("big.toml", cyclic_job(1000, 100000));
  EXPECT_EQ(run({"--job", job}), kExitRefused);
  expect_one_line(err_.str(),
                  "big.toml: the job has 99900000 segments (999 per cycle x 100000 repetitions), "
                  "more than max_job_segments = 100000 (at most 100 repetitions of this cycle)");
  // A job at the cap plans.
  const auto largest = write("largest.toml", cyclic_job(101, 1000));
  EXPECT_EQ(run({"--job", largest, "--quiet"}), kExitOk) << err_.str();
}

TEST_F(PlanCommand, TheCapsOfAGantrydConfigurationApply) {
  std::ifstream in(GANTRY_EXAMPLE_CONFIG);
  std::stringstream cfg;
  cfg << in.rdbuf();
  std::string text = cfg.str();
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"max_job_segments = 100000", "max_job_segments = 1000"},
        {"max_job_duration_s = 86400", "max_job_duration_s = 60"}}) {
    ASSERT_NE(text.find(from), std::string::npos) << from;
    text.replace(text.find(from), from.size(), to);
  }
  const auto config = write("gantryd.toml", text);
  const auto job = write("job.toml", cyclic_job(11, 40));            // 400 segments, over 100 s
  EXPECT_EQ(run({"--job", job, "--quiet"}), kExitOk) << err_.str();  // the defaults allow it
  EXPECT_EQ(run({"--job", job, "--config", config}), kExitRefused);
  expect_one_line(err_.str(), "job.toml: the job takes at least ");
  expect_one_line(err_.str(), "more than max_job_duration_s = 60.0 s");
  const auto longer = write("longer.toml", cyclic_job(11, 200));
  EXPECT_EQ(run({"--job", longer, "--config", config}), kExitRefused);
  expect_one_line(err_.str(), "more than max_job_segments = 1000 (at most 100 repetitions");
  const auto bad = write("bad.toml", "[can]\nbitrate = 1\n");
  EXPECT_EQ(run({"--job", job, "--config", bad}), kExitUsage);
  expect_one_line(err_.str(), "bad.toml:2: can.bitrate");
}

TEST_F(PlanCommand, RunningOutOfMemoryIsAnErrorNotAnAbort) {
  // 9 x 10000 segments: the layout needs vectors of several MB, refused as on a machine short
  // of memory.
  const auto job = write("job.toml", cyclic_job(10, 10000));
  testing::set_allocation_limit(1 << 20);
  const int rc = run({"--job", job});
  testing::set_allocation_limit(0);
  EXPECT_EQ(rc, kExitRefused);
  expect_one_line(err_.str(), "gantryctl plan: out of memory while planning or writing the result");
  EXPECT_EQ(run({"--job", job, "--quiet"}), kExitOk) << err_.str();  // and nothing is left over
}

TEST_F(PlanCommand, JobFileWithAsymmetricPerAxisLimits) {
  const auto job = write("job.toml", R"(
name = "test"
method = "545"
points = [[0, 0, 0], [100, 50, 20], [200, 0, 40], [250, 20, 0]]
[limits]
velocity = 200
acceleration = 2000
jerk = 2000
[limits.y]
velocity = [-100, 150]
)");
  ASSERT_EQ(run({"--job", job, "--summary", path("s.json")}), kExitOk) << err_.str();
  std::ifstream sj(path("s.json"));
  const auto j = nlohmann::json::parse(sj);
  EXPECT_EQ(j["method"], "545");
  EXPECT_LE(j["peak_velocity"][1].get<double>(), 150.0 * (1 + 1e-9));
}

TEST(JobFile, WindowedOption) {
  const std::string base = "points = [[0,0],[1,1]]\n[options]\nwindowed = ";
  for (const auto& [text, mode] : {std::pair{"\"on\"", PlanOptions::Windowing::kOn},
                                   std::pair{"\"off\"", PlanOptions::Windowing::kOff},
                                   std::pair{"\"auto\"", PlanOptions::Windowing::kAuto}}) {
    auto r = parse_job_file(base + text + "\n", "j.toml");
    ASSERT_TRUE(r.is_ok()) << r.error().message;
    EXPECT_EQ(r.value().request.options.windowing, mode);
  }
  EXPECT_EQ(parse_job_file("points = [[0,0],[1,1]]\n", "j.toml").value().request.options.windowing,
            PlanOptions::Windowing::kAuto);
  auto bad = parse_job_file(base + "true\n", "j.toml");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.error().message, "j.toml:3: options.windowed: must be \"on\", \"off\" or \"auto\"");
}

TEST(JobFile, ErrorsNameLineAndKey) {
  auto r = parse_job_file(
      "points = [[0,0],[1,1]]\n[limits]\nvelocity = 1\nacceleration = 2\njerk = 3\nspeed = 4\n",
      "j.toml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("j.toml:6: limits.speed: unknown key"), std::string::npos)
      << r.error().message;
  r = parse_job_file("points = [[0,0],[1]]\n", "j.toml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("points[1]: has 1 values, expected 2"), std::string::npos)
      << r.error().message;
  r = parse_job_file("points = [[0,0],[1,1]]\nmethod = \"999\"\n", "j.toml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("j.toml:2: method"), std::string::npos) << r.error().message;
  r = parse_job_file("points = [[0,0],[1,1]\n", "j.toml");  // TOML syntax error
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("j.toml:"), std::string::npos) << r.error().message;
  r = parse_job_file(
      "points = [[0,0],[1,1]]\n[limits]\nvelocity = [5, 10]\nacceleration = 1\njerk = 1\n",
      "j.toml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("min < 0 < max"), std::string::npos) << r.error().message;
}

TEST(JobFile, CycleAndBoundary) {
  auto r = parse_job_file(
      "method = \"5455\"\npoints = [[0],[1],[2],[3]]\n[start]\nvelocity = [1.5]\n"
      "[cycle]\nrepetitions = 3\njerk = [100]\n",
      "j.toml");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r.value().request.repetitions, 3);
  EXPECT_EQ(r.value().request.cycle_jerk, std::vector<double>{100});
  EXPECT_EQ(r.value().request.start.velocity, std::vector<double>{1.5});
  EXPECT_FALSE(r.value().has_limits);
}

}  // namespace
}  // namespace gantry::cli
