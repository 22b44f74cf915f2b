// Soak: random jobs through the whole stack (planner thread, ring, RT loop, CANopen master,
// simulated drives on the in-process bus) for a given number of cycles. PASS only if every job
// ended as it should (completed, or refused at planning because its path leaves the workspace),
// no fault happened, every setpoint of every completed job reached every drive (as many as the
// plan has, each within one count, no SYNC gap), no wait timed out, and the daemon's resident
// memory (less the drives' growing setpoint records) grew by at most --rss-growth-kib. Results:
// docs/benchmarks.md; ctest runs a short one (soak_short, 10^5 cycles at 500 us).
// With --buffered P each job is, with probability P, followed by one committed while it moves
// (PLCopen "buffered"); the soak then reports the idle cycles between the last setpoint of a
// job and the first of the buffered one after it, as the controller counts them.
//
//   soak_bench [--cycles N (default $GANTRY_SOAK_CYCLES or 1000000)] [--seed 1]
//              [--period-us 1000] [--rss-growth-kib 4096] [--buffered 0]

#include <spdlog/sinks/null_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "gantry/runtime/system.hpp"
#include "gantry/sampling.hpp"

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
  if (const char* env = std::getenv("GANTRY_SOAK_CYCLES")) cycles = std::stoull(env);
  unsigned seed = 1;
  std::uint32_t period_us = 1000;
  long rss_growth_kib = 4096;
  double buffered = 0.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--cycles") {
      cycles = std::stoull(argv[i + 1]);
    } else if (k == "--seed") {
      seed = static_cast<unsigned>(std::stoul(argv[i + 1]));
    } else if (k == "--period-us") {
      period_us = static_cast<std::uint32_t>(std::stoul(argv[i + 1]));
    } else if (k == "--buffered") {
      buffered = std::stod(argv[i + 1]);
    } else if (k == "--rss-growth-kib") {
      rss_growth_kib = std::stol(argv[i + 1]);
    } else {
      std::fprintf(stderr, "soak_bench: unknown option %s\n", k.c_str());
      return 2;
    }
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
  // A faster cycle than the bus-load check allows on a real bus: the in-process bus has no
  // bitrate, so a short soak covers many cycles. TPDO silence stays 100 ms.
  config.cycle_period_us = period_us;
  config.tpdo_silence_cycles = static_cast<int>(std::max<std::uint32_t>(3, 100'000 / period_us));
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
  bool timed_out = false;
  for (int i = 0; i < 3000 && g.controller().state() != daemon::motion::State::kStandstill; ++i) {
    pump(0.01);
  }
  if (g.controller().state() != daemon::motion::State::kStandstill) {
    std::printf("the drives did not reach Standstill within 30 s\nFAIL\n");
    return 1;
  }

  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(10, 290), uy(10, 200), uz(20, 120);
  std::map<std::string, int> refusals;  // why jobs were refused, by message
  std::uniform_int_distribution<int> npts(2, 6), method(0, 3);
  std::vector<JobRecord> jobs;
  std::map<std::string, int> outcomes;
  std::vector<std::string> fault_causes;
  const long rss_start = rss_kib();
  long rss_min = rss_start, rss_max = rss_start;
  const std::uint64_t cycles_start = g.shared().cycles.load();
  const auto t_start = std::chrono::steady_clock::now();
  std::uint8_t next_id = 1;
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  const auto random_job = [&] {
    proto::BusJob bj;
    bj.id = next_id;
    next_id = static_cast<std::uint8_t>(next_id % 255 + 1);
    bj.start_when_planned = true;
    const int n = npts(rng);
    bj.request.method = kAllMethods[method(rng)];
    bj.request.via_points.resize(n, 3);
    for (int i = 0; i < n; ++i) bj.request.via_points.row(i) << ux(rng), uy(rng), uz(rng);
    bj.request.limits = config.machine().limits;
    return bj;
  };
  // The job committed while the one ahead moved, if any: the next round waits for it instead of
  // submitting one.
  std::optional<proto::BusJob> pending;
  std::uint32_t finished_before = g.shared().finished_count.load();
  int buffered_submitted = 0;
  // A job buffered behind the last one is waited for too, past the cycle count.
  while (pending || g.shared().cycles.load() - cycles_start < cycles) {
    proto::BusJob bj;
    if (pending) {
      bj = std::move(*pending);
      pending.reset();
    } else {
      bj = random_job();
      finished_before = g.shared().finished_count.load();
      g.controller().submit_job(bj);
    }
    const bool buffer_next = buffered > 0.0 && coin(rng) < buffered;
    // Until the job ends one way or another: done, or refused (then back in Standstill at once).
    bool started = false;
    JobRecord rec;
    rec.id = bj.id;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    for (;;) {
      pump(0.002);
      if (std::chrono::steady_clock::now() > give_up) {
        timed_out = true;
        std::printf("job %d: no end within 60 s (state %s)\n", bj.id,
                    proto::to_string(g.controller().state()));
        break;
      }
      if (!started && g.shared().started_job.load() == bj.id &&
          g.shared().job_start_ns.load() > (jobs.empty() ? 0 : jobs.back().start_ns)) {
        started = true;
        rec.start_ns = g.shared().job_start_ns.load();
        if (auto t = g.streamer().last_started()) rec.plan = *t;
        if (buffer_next && g.shared().cycles.load() - cycles_start < cycles) {
          // Committed while this one moves: planned from where it ends, started in the cycle
          // after its last setpoint.
          pending = random_job();
          g.controller().submit_job(*pending);
          ++buffered_submitted;
        }
      }
      const bool idle = g.controller().state() == daemon::motion::State::kStandstill &&
                        !g.shared().moving.load() && !g.streamer().streaming();
      // With a job buffered behind it the machine is never idle in between: this job is done
      // when the count of finished jobs moves.
      if (started && pending && g.shared().finished_count.load() != finished_before) {
        finished_before = g.shared().finished_count.load();
        rec.completed = true;
        break;
      }
      if (g.shared().finished_count.load() != finished_before && idle) {
        rec.completed = true;
        break;
      }
      if (idle && !started && g.controller().group().status().job == 0) {
        ++refusals[proto::to_string(g.controller().group().status().last_error)];
        break;  // refused
      }
      if (g.controller().state() == daemon::motion::State::kErrorStop) break;
    }
    const char* outcome = rec.completed ? "completed"
                          : g.controller().state() == daemon::motion::State::kErrorStop
                              ? "error_stop"
                              : "refused";
    ++outcomes[outcome];
    if (rec.completed) jobs.push_back(std::move(rec));
    if (timed_out) break;
    if (g.controller().state() == daemon::motion::State::kErrorStop) {
      // A fault is a terminal state too: note its cause, reset, power on and go on, as an
      // operator would. Only completed jobs are checked setpoint by setpoint below.
      const auto st = g.controller().group().status();
      fault_causes.push_back(
          std::string(proto::to_string(static_cast<proto::FaultCode>(st.last_fault))) +
          " on node " + std::to_string(g.shared().fault_node.load()));
      pending.reset();  // a fault ends what was queued behind the job too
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

  // Every completed job's setpoints, in the drives' records, in order, within one count: as many
  // as the plan has, each one compared.
  std::uint64_t checked = 0, mismatched = 0, sync_gaps = 0, expected = 0, missing = 0;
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
        std::vector<double> want(n);
        for (std::size_t i = 0; i < n; ++i) {
          want[i] = std::round(
              job.plan.state(d, sample_time(i, job.plan.duration(), g.period_s())).p * 1000.0);
        }
        // The records carry the simulator's time of each SYNC, which on a loaded machine can lag
        // the loop's by a cycle or two: the job is where its setpoints match best near there. A
        // setpoint lost or repeated shifts the rest, so no offset matches them all.
        std::uint64_t best = UINT64_MAX;
        std::size_t at = k;
        for (std::size_t o = k > 8 ? k - 8 : 0; o <= k + 8 && o + n <= r.size(); ++o) {
          std::uint64_t bad = 0;
          for (std::size_t i = 0; i < n && bad < best; ++i)
            bad += std::abs(r[o + i].target - want[i]) > 1.0;
          if (bad < best) {
            best = bad;
            at = o;
          }
        }
        expected += n;
        if (best == UINT64_MAX) {
          missing += n;  // the records end before the job does
          continue;
        }
        checked += n;
        mismatched += best;
        k = at + n;
      }
    }
  }
  std::printf(
      "| cycles | period [us] | wall [s] | jobs completed | refused | error stop | setpoints "
      "expected / checked | lost or repeated | SYNC gaps | underruns | RSS start / min / max / "
      "end [KiB] |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::printf(
      "| %llu | %u | %.0f | %d | %d | %d | %llu / %llu | %llu | %llu | %llu | %ld / %ld / %ld / "
      "%ld |\n",
      static_cast<unsigned long long>(g.shared().cycles.load() - cycles_start), period_us, wall,
      outcomes["completed"], outcomes["refused"], outcomes["error_stop"],
      static_cast<unsigned long long>(expected), static_cast<unsigned long long>(checked),
      static_cast<unsigned long long>(mismatched + missing),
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
  // Idle cycles between a job's last setpoint and the first of the one buffered behind it.
  const std::vector<std::int64_t>& idle_cycles = g.controller().buffered_idle_cycles();
  std::map<std::int64_t, int> idle_histogram;
  for (std::int64_t c : idle_cycles) ++idle_histogram[c];
  if (buffered > 0.0) {
    std::printf("\nbuffered jobs: %d committed while the one ahead moved, %zu followed it;",
                buffered_submitted, idle_cycles.size());
    std::printf(" idle cycles between them:");
    for (const auto& [c, n] : idle_histogram)
      std::printf(" %lld x %d", static_cast<long long>(c), n);
    std::printf("\n");
  }
  for (const auto& c : fault_causes) std::printf("error stop (reset, went on): %s\n", c.c_str());
  for (const auto& [why, n] : refusals)
    std::printf("refused at planning: %d x %s\n", n, why.c_str());
  // The only refusal a random job may get is a path that leaves the workspace (via points near a
  // limit); anything else, any fault, any lost setpoint or wait that timed out, fails the soak.
  bool refusals_ok = true;
  for (const auto& [why, n] : refusals) refusals_ok = refusals_ok && why == "outside_workspace";
  const long growth = rss_end - record_kib - rss_start;
  const bool memory_ok = growth <= rss_growth_kib;
  std::printf("daemon memory growth %ld KiB (bound %ld KiB)\n", growth, rss_growth_kib);
  const bool ok = mismatched == 0 && missing == 0 && sync_gaps == 0 && checked == expected &&
                  fault_causes.empty() && refusals_ok && !timed_out && memory_ok &&
                  outcomes["completed"] > 0 &&
                  g.controller().state() == daemon::motion::State::kStandstill;
  std::printf("%s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
