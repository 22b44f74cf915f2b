// The whole stack in one process with machines of 1, 2, 4 and 6 axes: gantryd's System boots one
// simulated drive per configured axis, a job with one column per axis runs to its end and every
// drive arrives at its last via point; the harness checks p, v, a and j of every setpoint the RT
// loop commanded against the machine limits (tests/support/setpoint_checks.hpp). A 6-axis job
// also goes the bus's way: its frames (POINT 0x10..0x15) assembled, checked and run.

#include <gtest/gtest.h>

#include "../support/machine_axes.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "gantry_harness.hpp"

namespace gantry::runtime {
namespace {

const std::vector<std::string> kNames[] = {
    {"x"}, {"x", "y"}, {"x", "y", "z", "c"}, {"x", "y", "z", "a", "b", "c"}};

cfg::Config machine_of(const std::vector<std::string>& names) {
  auto c = cfg::parse_config(test::demo_config_with_axes(names), "axes_run.toml");
  EXPECT_TRUE(c) << (c ? "" : c.error().message);
  return c.value().config;
}

// Three via points from the origin, a different path per axis (all inside [-10, 300] mm).
Eigen::MatrixXd via_points(int axes) {
  Eigen::MatrixXd v(3, axes);
  for (int a = 0; a < axes; ++a) {
    v(0, a) = 0.0;
    v(1, a) = 20.0 + 7.0 * a;
    v(2, a) = 45.0 - 5.0 * a;
  }
  return v;
}

// The job ended completed, and every drive's last target is its axis's last via point.
void expect_arrived(Gantry& g, const Eigen::MatrixXd& v, std::uint8_t job) {
  const auto dones = g.replies_of<proto::Done>();
  ASSERT_EQ(dones.size(), 1u);
  EXPECT_EQ(dones[0].job, job);
  EXPECT_EQ(dones[0].outcome, proto::Outcome::kCompleted);
  std::lock_guard lock(g.sim().mutex());
  const auto& drives = g.sim().network().drives();
  ASSERT_EQ(drives.size(), static_cast<std::size_t>(v.cols()));
  for (int a = 0; a < v.cols(); ++a) {
    const auto& rec = drives[static_cast<std::size_t>(a)]->record().samples();
    ASSERT_FALSE(rec.empty()) << "axis " << a;
    EXPECT_EQ(rec.back().target, std::lround(v(2, a) * 1000.0)) << "axis " << a;
  }
}

class AxesRun : public ::testing::TestWithParam<int> {};

TEST_P(AxesRun, AJobWithOneColumnPerAxisRunsOnEveryDrive) {
  const auto& names = kNames[GetParam()];
  const int axes = static_cast<int>(names.size());
  Gantry g(machine_of(names));
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0))
      << "not ready";
  proto::BusJob bj;
  bj.id = 1;
  bj.start_when_planned = true;
  bj.request.method = Method::k445;
  bj.request.via_points = via_points(axes);
  bj.request.limits = g.sys().config().machine().limits;
  g.sys().controller().submit_job(std::move(bj));
  ASSERT_TRUE(g.run_until([&] { return !g.replies_of<proto::Done>().empty(); }, 20.0)) << "no DONE";
  expect_arrived(g, via_points(axes), 1);
}

INSTANTIATE_TEST_SUITE_P(OneTwoFourSix, AxesRun, ::testing::Values(0, 1, 2, 3),
                         [](const ::testing::TestParamInfo<int>& p) {
                           return std::to_string(kNames[p.param].size()) + "Axes";
                         });

TEST(AxesRunOnTheBus, ASixAxisJobSentAsFramesRuns) {
  Gantry g(machine_of(kNames[3]));
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0))
      << "not ready";
  Job job;
  job.request.method = Method::k445;
  job.request.via_points = via_points(6);
  proto::EncodeOptions o;
  o.job_id = 6;
  o.start_when_planned = true;
  o.axes = 6;
  auto frames = proto::encode_job(job, o);
  ASSERT_TRUE(frames) << frames.error().message;
  g.send_frames(frames.value());
  ASSERT_TRUE(g.run_until([&] { return !g.replies_of<proto::Done>().empty(); }, 20.0)) << "no DONE";
  EXPECT_TRUE(g.replies_of<proto::Rejection>().empty());
  expect_arrived(g, via_points(6), 6);
}

}  // namespace
}  // namespace gantry::runtime
