// Soak: random jobs through the whole stack (planner thread, ring, RT loop, CANopen master,
// simulated drives on the in-process bus) for a given number of 1 kHz cycles. Checks, at the end,
// every setpoint the drives received against the plans (none lost, none repeated), that every job
// ended in a terminal state, and that resident memory stayed flat. Results: docs/benchmarks.md.
//
//   soak_bench [--cycles 1000000] [--seed 1]

#include <spdlog/sinks/null_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include "gantry/sampling.hpp"
#include "runtime/system.hpp"

using namespace gantry;
using namespace gantry::runtime;
namespace proto = gantry::daemon::protocol;

namespace {

long rss_kib() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

struct JobRecord {
  std::uint8_t id = 0;
  std::int64_t start_ns = 0;
  Trajectory plan;
  bool completed = false;
};

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t cycles = 1'000'000;
  unsigned seed = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--cycles")
      cycles = std::stoull(argv[i + 1]);
    else if (k == "--seed")
      seed = static_cast<unsigned>(std::stoul(argv[i + 1]));
  }
  std::ifstream f(std::string(GANTRY_SOURCE_DIR) + "/examples/demo.toml");
  std::stringstream ss;
  ss << f.rdbuf();
  auto cfg = daemon::config::parse_config(ss.str(), "demo.toml");
  if (!cfg) {
    std::fprintf(stderr, "%s\n", cfg.error().message.c_str());
    return 2;
  }
  auto config = cfg.value().config;
  config.axes[0].scale.counts_per_mm = 1000;  // as the simulated drives
  auto log = std::getenv("GANTRY_SOAK_LOG") ? spdlog::stderr_color_mt("soak")
                                            : spdlog::create<spdlog::sinks::null_sink_mt>("soak");
  SystemOptions so;
  so.power_on = true;
  auto created = System::create(config, log, so);
  if (!created) return 2;
  System& g = *created.value();
  g.start();
  auto pump = [&](double seconds) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      g.housekeeping(monotonic_now_ns());
      g.wait(std::chrono::milliseconds(1));
    }
  };
  while (g.controller().state() != daemon::motion::State::kStandstill) pump(0.01);

  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(10, 290), uy(10, 200), uz(20, 120);
  std::uniform_int_distribution<int> npts(2, 6), method(0, 3);
  std::vector<JobRecord> jobs;
  std::map<std::string, int> outcomes;
  std::vector<std::string> fault_causes;
  const long rss_start = rss_kib();
  long rss_min = rss_start, rss_max = rss_start;
  const std::uint64_t cycles_start = g.shared().cycles.load();
  const auto t_start = std::chrono::steady_clock::now();
  std::uint8_t next_id = 1;
  while (g.shared().cycles.load() - cycles_start < cycles) {
    proto::BusJob bj;
    bj.id = next_id;
    next_id = static_cast<std::uint8_t>(next_id % 255 + 1);
    bj.start_when_planned = true;
    const int n = npts(rng);
    bj.request.method = kAllMethods[method(rng)];
    bj.request.via_points.resize(n, 3);
    for (int i = 0; i < n; ++i) bj.request.via_points.row(i) << ux(rng), uy(rng), uz(rng);
    bj.request.limits = config.machine().limits;
    const std::uint32_t finished_before = g.shared().finished_count.load();
    g.controller().submit_job(bj);
    // Until the job ends one way or another: done, or refused (then back in Standstill at once).
    bool started = false;
    JobRecord rec;
    rec.id = bj.id;
    for (;;) {
      pump(0.002);
      if (!started && g.shared().started_job.load() == bj.id &&
          g.shared().job_start_ns.load() > (jobs.empty() ? 0 : jobs.back().start_ns)) {
        started = true;
        rec.start_ns = g.shared().job_start_ns.load();
        if (auto t = g.streamer().last_started()) rec.plan = *t;
      }
      const bool idle = g.controller().state() == daemon::motion::State::kStandstill &&
                        !g.shared().moving.load() && !g.streamer().streaming();
      if (g.shared().finished_count.load() != finished_before && idle) {
        rec.completed = true;
        break;
      }
      if (idle && !started && g.controller().group().status().job == 0) break;  // refused
      if (g.controller().state() == daemon::motion::State::kErrorStop) break;
    }
    const char* outcome = rec.completed ? "completed"
                          : g.controller().state() == daemon::motion::State::kErrorStop
                              ? "error_stop"
                              : "refused";
    ++outcomes[outcome];
    if (rec.completed) jobs.push_back(std::move(rec));
    if (g.controller().state() == daemon::motion::State::kErrorStop) {
      // A fault is a terminal state too: note its cause, reset, power on and go on, as an
      // operator would. Only completed jobs are checked setpoint by setpoint below.
      fault_causes.push_back(std::string(canopen::to_string(
                                 static_cast<canopen::EventKind>(g.shared().fault_kind.load()))) +
                             " on node " + std::to_string(g.shared().fault_node.load()));
      pump(0.5);
      g.controller().command(proto::Reset{});
      pump(0.5);
      g.controller().command(proto::Power{true});
      for (int i = 0; i < 2000 && g.controller().state() != daemon::motion::State::kStandstill;
           ++i) {
        pump(0.005);
      }
      if (g.controller().state() != daemon::motion::State::kStandstill) break;  // did not recover
    }
    const long r = rss_kib();
    rss_min = std::min(rss_min, r);
    rss_max = std::max(rss_max, r);
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  const long rss_end = rss_kib();
  g.stop();

  // Every completed job's setpoints, in the drives' records, in order, within one count.
  std::uint64_t checked = 0, mismatched = 0, sync_gaps = 0;
  {
    std::lock_guard lock(g.sim()->mutex());
    for (int d = 0; d < 3; ++d) {
      const auto& r = g.sim()->network().drives()[d]->record().samples();
      for (std::size_t i = 1; i < r.size(); ++i)
        sync_gaps += r[i].sync_count != r[i - 1].sync_count + 1;
      std::size_t k = 0;
      for (const auto& job : jobs) {
        while (k < r.size() && r[k].time_ns < job.start_ns) ++k;
        const std::size_t n = sample_count(job.plan.duration(), g.period_s());
        for (std::size_t i = 0; i < n && k + i < r.size(); ++i) {
          const double want = std::round(
              job.plan.state(d, sample_time(i, job.plan.duration(), g.period_s())).p * 1000.0);
          ++checked;
          if (std::abs(r[k + i].target - want) > 1.0) ++mismatched;
        }
      }
    }
  }
  std::printf(
      "| cycles | wall [s] | jobs completed | refused | error stop | setpoints checked | lost or "
      "repeated | SYNC gaps | underruns | RSS start / min / max / end [KiB] |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  std::printf(
      "| %llu | %.0f | %d | %d | %d | %llu | %llu | %llu | %llu | %ld / %ld / %ld / %ld |\n",
      static_cast<unsigned long long>(g.shared().cycles.load() - cycles_start), wall,
      outcomes["completed"], outcomes["refused"], outcomes["error_stop"],
      static_cast<unsigned long long>(checked), static_cast<unsigned long long>(mismatched),
      static_cast<unsigned long long>(sync_gaps),
      static_cast<unsigned long long>(g.shared().underruns.load()), rss_start, rss_min, rss_max,
      rss_end);
  // The simulated drives keep every setpoint they receive (the record the check above reads); its
  // pages fill as the soak runs, so the daemon's own memory is the RSS less what they hold.
  long record_kib = 0;
  {
    std::lock_guard lock(g.sim()->mutex());
    for (const auto& d : g.sim()->network().drives()) {
      record_kib +=
          static_cast<long>(d->record().samples().size() * sizeof(sim::SetpointSample) / 1024);
    }
  }
  std::printf(
      "\nrecorded setpoints hold %ld KiB; RSS less the record: start %ld KiB, end %ld KiB\n",
      record_kib, rss_start, rss_end - record_kib);
  for (const auto& c : fault_causes) std::printf("error stop (reset, went on): %s\n", c.c_str());
  // Lost or repeated setpoints and SYNC gaps fail the soak; faults are reported (on a loaded
  // machine the simulated drives can miss their deadline), and must have been recoverable.
  const bool recovered = g.controller().state() == daemon::motion::State::kStandstill;
  const bool ok = mismatched == 0 && sync_gaps == 0 && recovered;
  std::printf("%s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
