#pragma once
// The whole stack in one process for tests: gantryd's System (RT loop, planner, controller) on the
// demo configuration with simulated drives, every reply on the bus and every setpoint the loop
// commanded recorded; at the end every setpoint is checked against the machine limits (p, v, a,
// j and the differences of the positions). Used by fault_test.cpp and feed_test.cpp.

#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>

#include "../support/setpoint_checks.hpp"
#include "gantry/job_file.hpp"
#include "gantry/runtime/system.hpp"

namespace gantry::runtime {

namespace cfg = daemon::config;
namespace proto = daemon::protocol;
using Clock = std::chrono::steady_clock;

inline std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The demo configuration with some keys replaced ("key = value" lines, first match).
inline cfg::Config config_with(const std::vector<std::pair<std::string, std::string>>& changes) {
  std::string text = read(std::string(GANTRY_SOURCE_DIR) + "/examples/demo.toml");
  for (const auto& [key, value] : changes) {
    const auto at = text.find("\n" + key + " = ");
    EXPECT_NE(at, std::string::npos) << key;
    const auto end = text.find('\n', at + 1);
    text.replace(at + 1, end - at - 1, key + " = " + value);
  }
  auto c = cfg::parse_config(text, "gantry_harness.toml");
  EXPECT_TRUE(c) << (c ? "" : c.error().message);
  return c.value().config;
}

// The demo configuration with the drives on nodes 4, 5, 6 (x, y, z).
inline cfg::Config config_on_nodes_4_to_6() {
  std::string text = read(std::string(GANTRY_SOURCE_DIR) + "/examples/demo.toml");
  for (const char* axis : {"x", "y", "z"}) {
    const auto at = text.find("node_id = ", text.find(std::string("[axes.") + axis + "]"));
    text.replace(at, 11, std::string("node_id = ") + char('4' + (axis[0] - 'x')));
  }
  for (char n = '1'; n <= '3'; ++n) {  // the drives' tables follow their nodes
    const auto at = text.find(std::string("[drives.") + n + "]");
    if (at != std::string::npos) text[at + 8] = static_cast<char>(n + 3);
  }
  auto c = cfg::parse_config(text, "gantry_harness.toml");
  EXPECT_TRUE(c) << (c ? "" : c.error().message);
  return c.value().config;
}

class Gantry {
 public:
  // keep_started = false: as gantryd runs without --record (no laid-out copy of a windowed job).
  explicit Gantry(const cfg::Config& config, StopPlanner stop_planner = {},
                  std::shared_ptr<spdlog::logger> log = nullptr,
                  std::function<void(std::vector<sim::DriveConfig>&)> adjust_sim_drives = {},
                  bool keep_started = true) {
    // GANTRY_TEST_LOG=1 shows the daemon's log of a failing case.
    if (!log) log = spdlog::get("gantry_harness");
    if (!log) {
      log = std::getenv("GANTRY_TEST_LOG")
                ? spdlog::stderr_color_mt("gantry_harness")
                : spdlog::create<spdlog::sinks::null_sink_mt>("gantry_harness");
    }
    SystemOptions o;
    o.power_on = true;
    o.stop_planner = std::move(stop_planner);
    o.adjust_sim_drives = std::move(adjust_sim_drives);
    o.keep_started = keep_started;
    auto s = System::create(config, log, o);
    EXPECT_TRUE(s);
    sys_ = std::move(s).value();
    can::InProcessBusOptions listen;
    listen.name = "gantry_harness-replies";
    listen.rx_capacity = 8192;
    listen.filters = {can::Filter::exact(0x681)};
    replies_ = sys_->network()->attach(listen);
    sys_->trace_setpoints(1 << 16);
    sys_->start();
  }
  // Every setpoint the loop commanded, from start to end, keeps the machine limits: p, v, a, j
  // of each, and the differences of the positions the drives were sent (docs/faults.md).
  ~Gantry() {
    sys_->stop();
    drain();
    const double dt = sys_->period_s();
    if (expect_cycles) {
      EXPECT_GT(trace_log_.size(), 100u);
    }
    EXPECT_EQ(test::check_setpoints(trace_log_, dt, sys_->config().machine().limits,
                                    static_cast<int>(sys_->config().axes.size())),
              "")
        << "a setpoint beyond the machine limits";
  }
  void drain() {
    SentSetpoint e;
    while (sys_->trace()->pop(e)) trace_log_.push_back(e);
    while (auto f = replies_->receive()) {
      if (auto r = proto::decode_reply(f->frame)) reply_log_.push_back(*r);
    }
  }

  bool run_until(const std::function<bool()>& done, double seconds) {
    const auto until = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < until) {
      sys_->housekeeping(monotonic_now_ns());
      drain();
      if (done()) return true;
      sys_->wait(std::chrono::milliseconds(1));
    }
    return done();
  }
  void run_for(double seconds) {
    run_until([] { return false; }, seconds);
  }
  void submit_example() {
    auto job = parse_job_file(
        read(std::string(GANTRY_SOURCE_DIR) + "/examples/pick-and-place.toml"), "job");
    ASSERT_TRUE(job);
    proto::BusJob bj;
    bj.id = 1;
    bj.start_when_planned = true;
    bj.request = job.value().request;
    sys_->controller().submit_job(std::move(bj));
  }
  // A short move through two via points in the middle of the workspace, from wherever the
  // gantry stands (a job after a fault, when the axes stopped somewhere along the example).
  void submit_short_move(std::uint8_t id) {
    proto::BusJob bj;
    bj.id = id;
    bj.start_when_planned = true;
    bj.request.method = Method::k445;
    bj.request.via_points.resize(2, 3);
    bj.request.via_points << 150, 100, 50, 170, 120, 60;
    bj.request.limits = sys_->config().machine().limits;
    sys_->controller().submit_job(std::move(bj));
  }
  // Sends frames (a job's, encoded) on the bus as a sender there would: one after the other,
  // the daemon running between two.
  void send_frames(const std::vector<can::Frame>& frames) {
    can::InProcessBusOptions send;
    send.name = "gantry_harness-sender";
    auto sender = sys_->network()->attach(send);
    for (const auto& f : frames) {
      sender->send(f);
      sender->flush();
      run_for(0.002);
    }
  }
  // Ready, then a job well into its motion (1.5 s of 5 s).
  void start_moving() {
    ASSERT_TRUE(run_until([&] { return state() == motion::State::kStandstill; }, 10.0))
        << "not ready";
    submit_example();
    ASSERT_TRUE(run_until([&] { return sys_->shared().commanded.read().index > 1500; }, 10.0))
        << "job did not move";
  }
  motion::State state() { return sys_->controller().state(); }
  // Every reply the daemon put on the bus so far (0x681), decoded, in order.
  const std::vector<proto::Reply>& replies() const { return reply_log_; }
  template <class R>
  std::vector<R> replies_of() const {
    std::vector<R> out;
    for (const auto& r : reply_log_) {
      if (const auto* x = std::get_if<R>(&r)) out.push_back(*x);
    }
    return out;
  }
  System& sys() { return *sys_; }
  // False for a case in which the cycle never starts (a drive that never appears).
  bool expect_cycles = true;
  const std::vector<SentSetpoint>& trace() const { return trace_log_; }
  EmbeddedSim& sim() { return *sys_->sim(); }

  // Largest step between consecutive targets of drive `d` from record entry `from` on, in mm, and
  // whether the last `tail` targets are equal (at rest).
  std::pair<double, bool> targets_after(int d, std::size_t from, std::size_t tail = 50) {
    std::lock_guard lock(sim().mutex());
    const auto& rec = sim().network().drives()[d]->record().samples();
    double step = 0.0;
    for (std::size_t i = std::max<std::size_t>(from, 1); i < rec.size(); ++i) {
      step = std::max(step, std::abs(rec[i].target - rec[i - 1].target) / 1000.0);
    }
    bool rest = rec.size() > tail;
    for (std::size_t i = rec.size() - tail; rest && i < rec.size(); ++i)
      rest = rec[i].target == rec.back().target;
    return {step, rest};
  }
  std::size_t record_size(int d) {
    std::lock_guard lock(sim().mutex());
    return sim().network().drives()[d]->record().samples().size();
  }

 private:
  std::unique_ptr<System> sys_;
  std::unique_ptr<can::InProcessBus> replies_;
  std::vector<proto::Reply> reply_log_;
  std::vector<SentSetpoint> trace_log_;
};

}  // namespace gantry::runtime
