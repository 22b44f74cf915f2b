// The job trace of gantryd on the in-process bus, fetched through its control socket as
// `gantryctl trace` does: every cycle of the job, as the RT loop commanded it (p, v, a, j and the
// target of each axis) and as the simulated drives took it (the target at its SYNC, the actual
// position at the next one), within the machine limits; and a trace shorter than its job keeps
// the first cycles and says so.

#include <grp.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "../../support/setpoint_checks.hpp"
#include "gantry/config/config.hpp"
#include "gantry/csv.hpp"
#include "gantry/runtime/rt_thread.hpp"
#include "gantry/runtime/system.hpp"
#include "trace_command.hpp"

namespace gantry::runtime {
namespace {

namespace fs = std::filesystem;
namespace proto = daemon::protocol;
using Clock = std::chrono::steady_clock;

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

class TraceFetch : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/gantry-trace-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    if (sys_) sys_->stop();
    fs::remove_all(dir_);
  }

  // gantryd with the demo's configuration, a control socket and `trace` as its [trace] table.
  void start(const std::string& trace) {
    const group* g = ::getgrgid(::getegid());
    std::string text = read_text(std::string(GANTRY_SOURCE_DIR) + "/examples/demo.toml");
    text += "\n[access]\ncontrol_socket = \"" + dir_ + "/control\"\ncontrol_group = \"" +
            std::string(g ? g->gr_name : "root") + "\"\n\n[trace]\n" + trace + "\n";
    auto config = daemon::config::parse_config(text, "demo.toml");
    ASSERT_TRUE(config) << config.error().message;
    auto log = spdlog::get("trace_fetch_test");
    if (!log) log = spdlog::create<spdlog::sinks::null_sink_mt>("trace_fetch_test");
    SystemOptions so;  // SCHED_FIFO as configured: a loaded machine must not starve the loop
    so.power_on = true;
    auto s = System::create(config.value().config, log, so);
    ASSERT_TRUE(s) << s.error().message;
    sys_ = std::move(s).value();
    sys_->trace_setpoints(1 << 16);
    sys_->start();
  }
  void pass() {
    sys_->housekeeping(monotonic_now_ns());
    SentSetpoint e;
    while (sys_->trace()->pop(e)) sent_.push_back(e);
    sys_->wait(std::chrono::milliseconds(1));
  }
  bool run_until(const std::function<bool()>& done, double seconds) {
    const auto until = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < until) {
      pass();
      if (done()) return true;
    }
    return done();
  }
  // A move of about 1.3 s from where the gantry stands (at the start: the origin), run to its end
  // and the trace's settling cycles.
  void run_job(std::uint8_t id) {
    ASSERT_TRUE(
        run_until([&] { return sys_->controller().state() == motion::State::kStandstill; }, 10.0));
    proto::BusJob bj;
    bj.id = id;
    bj.start_when_planned = true;
    bj.request.method = Method::k445;
    bj.request.via_points.resize(3, 3);
    bj.request.via_points << 0, 0, 0, 80, 40, 20, 150, 100, 50;
    bj.request.limits = sys_->config().machine().limits;
    sys_->controller().submit_job(std::move(bj));
    ASSERT_TRUE(run_until(
        [&] {
          return sys_->controller().last_done_job() == id &&
                 sys_->controller().state() == motion::State::kStandstill;
        },
        30.0))
        << "job " << int{id} << " not done: state " << static_cast<int>(sys_->controller().state())
        << ", faults " << sys_->controller().faults_seen() << ", underruns "
        << sys_->shared().underruns.load();
    ASSERT_TRUE(run_until([&] { return !sys_->job_trace()->recording(); }, 5.0));
    pass();
  }
  cli::FetchedTrace fetch() {
    auto client = cli::ControlClient::connect(dir_ + "/control", 0x681);
    EXPECT_TRUE(client) << client.error().message;
    if (!client) return {};
    auto t = cli::fetch_trace(*client.value(), 5.0, [&] { pass(); });
    EXPECT_TRUE(t) << t.error().message;
    return t ? t.value() : cli::FetchedTrace{};
  }

  std::string dir_;
  std::unique_ptr<System> sys_;
  std::vector<SentSetpoint> sent_;
};

TEST_F(TraceFetch, TheTraceIsWhatTheLoopCommandedAndWhatTheDrivesTook) {
  start("cycles = 30000");
  run_job(5);
  const cli::FetchedTrace t = fetch();
  // Over the socket, bit for bit what the daemon keeps.
  ASSERT_EQ(t.rows.size(), sys_->job_trace()->rows().size());
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    ASSERT_EQ(t.rows[k], sys_->job_trace()->rows()[k]) << "row " << k;
  }
  EXPECT_EQ(t.header.job_id, 5u);
  EXPECT_TRUE(t.header.complete);
  EXPECT_EQ(t.header.dropped, 0u);
  EXPECT_EQ(t.header.lost, 0u);
  EXPECT_EQ(t.header.capacity, 30000u);
  EXPECT_EQ(t.header.period_us, 1000u);
  ASSERT_EQ(t.header.axes.size(), 3u);
  EXPECT_EQ(t.header.axes[1], (proto::TraceAxis{"y", 1000.0, 1, 0}));

  // The job from its first setpoint to its last, then 50 cycles at rest; one row per SYNC.
  ASSERT_GT(t.rows.size(), 1000u);
  EXPECT_EQ(t.rows.front().flags & kFirstOfJob, kFirstOfJob);
  std::size_t last = 0;
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    EXPECT_EQ(t.rows[k].sync, t.rows.front().sync + k);
    EXPECT_EQ(t.rows[k].job_id, 5u);
    if (t.rows[k].flags & kLastOfJob && !last) last = k;
  }
  ASSERT_GT(last, 0u);
  EXPECT_EQ(t.rows[last].index, last);
  EXPECT_EQ(t.rows.size(), last + 1 + 50);

  // Every row is the loop's record of that cycle.
  std::map<std::uint64_t, const SentSetpoint*> by_sync;
  for (const auto& e : sent_) {
    if (e.sent) by_sync[e.sync] = &e;
  }
  std::vector<SentSetpoint> as_sent;
  for (const auto& r : t.rows) {
    const SentSetpoint* e = by_sync.at(r.sync);
    for (int a = 0; a < 3; ++a) {
      ASSERT_EQ(r.p[a], e->setpoint.position[a]);
      ASSERT_EQ(r.v[a], e->setpoint.velocity[a]);
      ASSERT_EQ(r.a[a], e->setpoint.acceleration[a]);
      ASSERT_EQ(r.j[a], e->setpoint.jerk[a]);
      ASSERT_EQ(r.target[a], e->targets[a]);
    }
    as_sent.push_back(*e);
  }
  // p, v, a, j of every row within the machine limits, and continuous (finite differences).
  EXPECT_EQ(test::check_setpoints(as_sent, sys_->period_s(), sys_->config().machine().limits), "");

  // Every row is what each drive took at that SYNC, and the actual position it reported at the
  // next one. The drive counts the bus's SYNCs from its own start: one offset for all rows.
  sys_->stop();
  std::lock_guard lock(sys_->sim()->mutex());
  for (int d = 0; d < 3; ++d) {
    const auto& rec = sys_->sim()->network().drives()[d]->record().samples();
    std::map<std::uint64_t, const sim::SetpointSample*> at;
    for (const auto& s : rec) at[s.sync_count] = &s;
    std::int64_t offset = 0;
    bool have_offset = false;
    for (const auto& s : rec) {
      if (s.target == t.rows.front().target[d] && at.count(s.sync_count + 1) &&
          at.at(s.sync_count + 1)->target == t.rows[1].target[d] && !have_offset) {
        // The first row's target is the rest position; the sample after it may repeat it: take
        // the offset at which the whole trace matches.
        const std::int64_t o = static_cast<std::int64_t>(s.sync_count) -
                               static_cast<std::int64_t>(t.rows.front().sync);
        bool all = true;
        for (const auto& r : t.rows) {
          auto it = at.find(r.sync + o);
          if (it == at.end() || it->second->target != r.target[d]) {
            all = false;
            break;
          }
        }
        if (all) {
          offset = o;
          have_offset = true;
        }
      }
    }
    ASSERT_TRUE(have_offset) << "drive " << d << ": no SYNC offset matches every target";
    std::size_t with_actual = 0;
    for (std::size_t k = 0; k < t.rows.size(); ++k) {
      const auto& r = t.rows[k];
      const auto took = at.at(r.sync + offset);
      EXPECT_EQ(took->target, r.target[d]) << "drive " << d << " row " << k;
      EXPECT_TRUE(took->followed) << "drive " << d << " row " << k;
      if (!r.actual_valid[d]) {
        // Only where the drive's answer was not there in time: in the cycle after next (when
        // the master had read the TPDO of the next SYNC) its last TPDO was older.
        const SentSetpoint* after = by_sync.count(r.sync + 2) ? by_sync.at(r.sync + 2) : nullptr;
        ASSERT_NE(after, nullptr) << "row " << k;
        EXPECT_TRUE(!after->actual_valid[d] || after->actual_age[d] != 1)
            << "drive " << d << " row " << k << ": its answer came, but is not in the trace";
        continue;
      }
      ++with_actual;
      auto next = at.find(r.sync + offset + 1);
      ASSERT_NE(next, at.end());
      EXPECT_EQ(next->second->actual, r.actual[d]) << "drive " << d << " row " << k;
    }
    // A TPDO that comes a cycle late (the simulated drives run in a thread of normal priority
    // here, on a loaded machine) is overwritten by the next before the loop reads it: that row
    // has no actual (checked above). Most come in time; the last rows' answers come after the
    // trace ended, and are there too.
    EXPECT_GE(with_actual, t.rows.size() / 2) << "drive " << d << ": rows without an actual";
    EXPECT_TRUE(t.rows.back().actual_valid[d]);
  }
}

TEST_F(TraceFetch, AJobLongerThanTheTraceKeepsItsFirstCyclesAndSaysSo) {
  start("seconds = 0.2");
  run_job(6);
  const cli::FetchedTrace t = fetch();
  ASSERT_EQ(t.rows.size(), 200u);
  EXPECT_EQ(t.header.capacity, 200u);
  EXPECT_EQ(t.rows.front().index, 0u);
  EXPECT_EQ(t.rows.back().index, 199u);
  // What was not kept: the job's other cycles and the 50 settling ones.
  std::uint32_t count = 0;
  for (const auto& e : sent_) {
    if (e.from_ring && e.setpoint.job_id == 6) count = e.setpoint.count;
  }
  EXPECT_EQ(t.header.dropped + 200u, count + 50u);
  std::ostringstream csv;
  cli::write_trace_csv(t, csv);
  std::istringstream lines(csv.str());
  std::string l1, l2, l3;
  std::getline(lines, l1);
  std::getline(lines, l2);
  std::getline(lines, l3);
  EXPECT_EQ(l1, "# gantryd trace: job 6, 200 cycles of 1000 us");
  EXPECT_EQ(l2, "# the trace is full: the first 200 of " + std::to_string(count + 50) +
                    " cycles are kept ([trace] cycles = 200)");
  EXPECT_EQ(
      l3.rfind("t,t_woke,job,index,flags,x_p,x_v,x_a,x_j,x_target,x_actual,x_following_error,y_p",
               0),
      0u);
}

TEST_F(TraceFetch, TheCsvHasTheDocumentedColumns) {
  start("cycles = 30000");
  run_job(7);
  const cli::FetchedTrace t = fetch();
  ASSERT_FALSE(t.rows.empty());
  std::ostringstream csv;
  cli::write_trace_csv(t, csv);
  // The header line of docs/trace.md, word for word.
  const std::string doc = read_text(std::string(GANTRY_SOURCE_DIR) + "/docs/trace.md");
  std::istringstream lines(csv.str());
  std::string line, header;
  std::size_t rows = 0;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header.empty()) {
      header = line;
    } else {
      ++rows;
    }
  }
  EXPECT_NE(doc.find("\n" + header + "\n"), std::string::npos) << header;
  EXPECT_EQ(rows, t.rows.size());
  // Following error = commanded position - actual, in mm, on a row in the middle of the move.
  const proto::TraceRow& r = t.rows[t.rows.size() / 2];
  ASSERT_TRUE(r.actual_valid[0]);
  const std::string want = "," + gantry::format_number(r.p[0] - r.actual[0] / 1000.0) + ",";
  std::istringstream again(csv.str());
  for (std::size_t k = 0; std::getline(again, line);) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    if (k++ == t.rows.size() / 2) {
      EXPECT_NE(line.find(want), std::string::npos) << line;
      break;
    }
  }
}

}  // namespace
}  // namespace gantry::runtime
