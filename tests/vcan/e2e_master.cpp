// The master side of the end-to-end vcan test, and its checker.
//
//   gantry_e2e_master run   --interface vcan0 --nodes 1,2,3 --cycles 150 --period-us 10000
//                           --sent sent.csv
//   gantry_e2e_master check --nodes 1,2,3 --sent sent.csv --record record.csv --dump candump.log
//
// "run" boots the drives with the CANopen master over SocketCanBus, enables them, streams a short
// ramp of distinct targets (one per cycle and drive), holds the last one, disables and exits. It
// writes every streamed target and the number of SYNCs sent. "check" compares that with what the
// simulated drives recorded (gantry-sim's setpoint CSV) and with what candump saw on the wire.

#include <poll.h>
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "gantry/can/bus_event_text.hpp"
#include "gantry/canopen/master.hpp"
#include "gantry/socketcan/socketcan_bus.hpp"

namespace {

using gantry::can::Frame;

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct Args {
  std::string mode;
  std::string interface = "vcan0";
  std::vector<int> nodes = {1, 2, 3};
  int cycles = 200;
  int period_us = 10000;
  std::string sent = "sent.csv";
  std::string record;
  std::string dump;
};

std::vector<int> parse_nodes(const std::string& s) {
  std::vector<int> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(std::atoi(item.c_str()));
  return out;
}

bool parse(int argc, char** argv, Args* a) {
  if (argc < 2) return false;
  a->mode = argv[1];
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--interface") {
      a->interface = v;
    } else if (k == "--nodes") {
      a->nodes = parse_nodes(v);
    } else if (k == "--cycles") {
      a->cycles = std::atoi(v.c_str());
    } else if (k == "--period-us") {
      a->period_us = std::atoi(v.c_str());
    } else if (k == "--sent") {
      a->sent = v;
    } else if (k == "--record") {
      a->record = v;
    } else if (k == "--dump") {
      a->dump = v;
    } else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      return false;
    }
  }
  return a->mode == "run" || a->mode == "check";
}

// ---------------------------------------------------------------------------------------- run

int run(const Args& a) {
  gantry::can::SocketCanOptions bus_options;
  bus_options.tx_queue_capacity = 256;
  auto opened = gantry::can::SocketCanBus::open(a.interface, bus_options);
  if (!opened) {
    std::fprintf(stderr, "e2e: %s\n", opened.error().message.c_str());
    return 2;
  }
  gantry::can::SocketCanBus& bus = *opened.value();

  gantry::canopen::MasterConfig config;
  config.cycle_period_us = static_cast<std::uint32_t>(a.period_us);
  config.sync_counter_overflow = 240;  // the counter byte lets candump prove there is no gap
  // UML's timer is coarse (wake-ups late by milliseconds): generous supervision limits, since
  // this test is about every setpoint arriving, not about timing.
  // Under load a UML process can wait hundreds of milliseconds for the CPU.
  config.drive_heartbeat_timeout_ns = 3'000'000'000;
  config.max_missed_tpdo = 100;
  for (int n : a.nodes) {
    gantry::canopen::DriveSetup d;
    d.node_id = static_cast<std::uint8_t>(n);
    d.master_heartbeat_timeout_ms = 3000;
    config.drives.push_back(d);
  }
  if (const gantry::Status usable = gantry::canopen::validate(config); !usable) {
    std::fprintf(stderr, "e2e: bad master configuration: %s\n", usable.message().c_str());
    return 2;
  }

  gantry::canopen::Master master(config);
  gantry::can::BusSink sink(bus);
  const std::size_t drives = master.drive_count();
  std::vector<std::int32_t> targets(drives, 0);
  std::vector<std::int32_t> base(drives, 0);
  std::vector<std::vector<std::int32_t>> streamed(drives);

  enum class Phase { kBoot, kEnable, kStream, kHold, kDisable, kDone };
  Phase phase = Phase::kBoot;
  int k = 0;
  int hold = 0;
  int incomplete = 0;
  const std::int64_t t0 = now_ns();
  const std::int64_t give_up = t0 + 60'000'000'000;
  master.start(t0);
  int status = 0;

  while (phase != Phase::kDone) {
    std::int64_t now = now_ns();
    if (now > give_up) {
      std::fprintf(stderr, "e2e: FAIL: gave up after 60 s in phase %d\n", static_cast<int>(phase));
      status = 1;
      break;
    }
    while (auto f = bus.receive()) master.on_frame(f->frame, f->timestamp_ns, sink);
    while (auto e = bus.poll_event()) {
      std::fprintf(stderr, "e2e: bus event %s (0x%08x)\n", gantry::can::to_string(e->kind),
                   e->detail);
      if (e->kind == gantry::can::BusEventKind::kBusOff) master.on_bus_off(now);
    }
    master.poll(now, sink);
    while (auto ev = master.pop_event()) {
      // Late cycles are routine under UML's coarse timer; the total is in the summary.
      if (ev->kind == gantry::canopen::EventKind::kSyncMissed) continue;
      std::fprintf(stderr, "e2e: %.3f s node %d %s code 0x%x detail 0x%x\n",
                   (ev->time_ns - t0) * 1e-9, ev->node, gantry::canopen::to_string(ev->kind),
                   ev->code, ev->detail);
    }
    if (master.boot_failed()) {
      std::fprintf(stderr, "e2e: FAIL: boot failed\n");
      status = 1;
      break;
    }

    if (phase == Phase::kBoot && master.booted()) {
      std::fprintf(stderr, "e2e: booted after %.3f s\n", (now - t0) * 1e-9);
      master.enable(now);
      phase = Phase::kEnable;
    }
    if (phase != Phase::kBoot && now >= master.next_cycle_deadline()) {
      if (phase == Phase::kEnable || phase == Phase::kDisable) {
        for (std::size_t i = 0; i < drives; ++i) targets[i] = master.status(i).position_actual;
      } else if (phase == Phase::kStream) {
        // Distinct, rising targets per drive, so every one of them is recognisable downstream.
        for (std::size_t i = 0; i < drives; ++i) {
          targets[i] = base[i] + (k + 1) * static_cast<std::int32_t>(3 * (i + 1));
        }
      }
      const gantry::canopen::CycleReport report = master.cycle(now, targets, sink);
      if (report.sent) {
        if (phase == Phase::kStream) {
          // Only what really went out counts as streamed: the master sends no RPDO to a drive
          // whose feedback went stale. Such a cycle is a gap the check will report.
          bool all = report.rpdos == drives;
          for (std::size_t i = 0; i < drives; ++i) {
            if (master.status(i).target == targets[i]) {
              streamed[i].push_back(targets[i]);
            } else {
              all = false;
            }
          }
          if (!all) {
            ++incomplete;
            std::fprintf(stderr, "e2e: cycle %d: only %d of %zu RPDOs carried the target\n", k,
                         report.rpdos, drives);
          }
          if (++k == a.cycles) phase = Phase::kHold;
        } else if (phase == Phase::kHold) {
          // The drives record a setpoint at the SYNC after its RPDO: keep cycling a little.
          if (++hold == 20) {
            master.disable(now);
            phase = Phase::kDisable;
            hold = 0;
          }
        } else if (phase == Phase::kDisable) {
          if (++hold == 20) phase = Phase::kDone;
        }
      }
      if (phase == Phase::kEnable && master.all_enabled()) {
        std::fprintf(stderr, "e2e: enabled after %.3f s\n", (now - t0) * 1e-9);
        for (std::size_t i = 0; i < drives; ++i) base[i] = master.status(i).position_actual;
        phase = Phase::kStream;
      }
    }
    bus.flush();

    // Sleep until the next deadline or a frame, whichever comes first.
    now = now_ns();
    std::int64_t wait_ns = 1'000'000;
    if (phase != Phase::kBoot) {
      wait_ns = std::clamp<std::int64_t>(master.next_cycle_deadline() - now, 0, 1'000'000);
    }
    pollfd p{bus.fd(), POLLIN, 0};
    const timespec ts{0, static_cast<long>(wait_ns)};
    ppoll(&p, 1, &ts, nullptr);
  }

  const gantry::can::BusCounters c = bus.counters();
  std::fprintf(
      stderr,
      "e2e: SYNCs sent %llu (periods missed %llu), frames sent %llu received %llu, "
      "queued %llu dropped %llu enobufs %llu rx_overflow %llu\n",
      static_cast<unsigned long long>(master.sync().sent()),
      static_cast<unsigned long long>(master.sync().missed()),
      static_cast<unsigned long long>(c.sent), static_cast<unsigned long long>(c.received),
      static_cast<unsigned long long>(c.queued), static_cast<unsigned long long>(c.dropped),
      static_cast<unsigned long long>(c.enobufs), static_cast<unsigned long long>(c.rx_overflow));
  if (incomplete != 0) {
    std::fprintf(stderr, "e2e: FAIL: %d streaming cycles did not reach every drive\n", incomplete);
    status = 1;
  }
  if (c.dropped != 0 || sink.dropped() != 0) {
    std::fprintf(stderr, "e2e: FAIL: frames were dropped on the way out\n");
    status = 1;
  }

  std::ofstream out(a.sent);
  out << "# syncs_sent " << master.sync().sent() << "\n";
  out << "node,index,target\n";
  for (std::size_t i = 0; i < drives; ++i) {
    for (std::size_t j = 0; j < streamed[i].size(); ++j) {
      out << a.nodes[i] << ',' << j << ',' << streamed[i][j] << '\n';
    }
  }
  if (!out) {
    std::fprintf(stderr, "e2e: FAIL: cannot write %s\n", a.sent.c_str());
    return 1;
  }
  return status;
}

// -------------------------------------------------------------------------------------- check

struct Sample {
  std::uint64_t sync = 0;
  std::int32_t target = 0;
  bool followed = false;
};

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::stringstream in(line);
  std::string item;
  while (std::getline(in, item, sep)) out.push_back(item);
  return out;
}

int failures = 0;
void fail(const std::string& what) {
  std::fprintf(stderr, "e2e check: FAIL: %s\n", what.c_str());
  ++failures;
}

int check(const Args& a) {
  // What the master streamed.
  std::map<int, std::vector<std::int32_t>> sent;
  std::uint64_t syncs_sent = 0;
  {
    std::ifstream in(a.sent);
    if (!in) fail("cannot read " + a.sent);
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("# syncs_sent ", 0) == 0) syncs_sent = std::stoull(line.substr(13));
      if (line.empty() || line[0] == '#' || line.rfind("node", 0) == 0) continue;
      const auto f = split(line, ',');
      if (f.size() == 3) sent[std::stoi(f[0])].push_back(std::stoi(f[2]));
    }
  }
  // What the drives took over (gantry-sim record: node,sync,time_ns,target,actual,followed).
  std::map<int, std::vector<Sample>> record;
  {
    std::ifstream in(a.record);
    if (!in) fail("cannot read " + a.record);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line.rfind("node", 0) == 0) continue;
      const auto f = split(line, ',');
      if (f.size() < 6) continue;
      record[std::stoi(f[0])].push_back({std::stoull(f[1]),
                                         static_cast<std::int32_t>(std::stol(f[3])),
                                         f[5] == "1" || f[5] == "true"});
    }
  }
  for (int node : a.nodes) {
    const auto& s = sent[node];
    auto& r = record[node];
    std::sort(r.begin(), r.end(), [](const Sample& x, const Sample& y) { return x.sync < y.sync; });
    if (s.empty()) {
      fail("node " + std::to_string(node) + ": the master streamed nothing");
      continue;
    }
    auto first =
        std::find_if(r.begin(), r.end(), [&](const Sample& x) { return x.target == s[0]; });
    if (first == r.end()) {
      fail("node " + std::to_string(node) + ": the first streamed target " + std::to_string(s[0]) +
           " never reached the drive (" + std::to_string(r.size()) + " samples recorded)");
      continue;
    }
    const std::size_t start = static_cast<std::size_t>(first - r.begin());
    if (r.size() - start < s.size()) {
      fail("node " + std::to_string(node) + ": " + std::to_string(r.size() - start) +
           " setpoints recorded from the first streamed one, " + std::to_string(s.size()) +
           " sent");
      continue;
    }
    int mismatches = 0;
    for (std::size_t m = 0; m < s.size(); ++m) {
      const Sample& x = r[start + m];
      if (x.target != s[m] || x.sync != r[start].sync + m || !x.followed) {
        if (++mismatches <= 5) {
          fail("node " + std::to_string(node) + " setpoint " + std::to_string(m) + ": sent " +
               std::to_string(s[m]) + ", drive took " + std::to_string(x.target) + " at SYNC " +
               std::to_string(x.sync) + " (expected SYNC " + std::to_string(r[start].sync + m) +
               (x.followed ? ")" : ", not following)"));
        }
      }
    }
    std::printf(
        "e2e check: node %d: %zu setpoints sent, %zu matched in order at consecutive SYNCs "
        "%llu..%llu\n",
        node, s.size(), s.size() - static_cast<std::size_t>(mismatches),
        static_cast<unsigned long long>(r[start].sync),
        static_cast<unsigned long long>(r[start].sync + s.size() - 1));
  }

  // What candump saw: "(time) vcan0 ID#DATA".
  std::ifstream in(a.dump);
  if (!in) fail("cannot read " + a.dump);
  std::map<std::uint32_t, std::uint64_t> by_id;
  std::map<int, std::vector<std::int32_t>> wire_targets;
  std::uint64_t syncs = 0, sync_gaps = 0;
  int last_counter = -1;
  bool nmt_start = false;
  std::string line;
  while (std::getline(in, line)) {
    const auto f = split(line, ' ');
    if (f.size() < 3) continue;
    const std::string& cf = f[2];
    const auto hash = cf.find('#');
    if (hash == std::string::npos) continue;
    const std::uint32_t id =
        static_cast<std::uint32_t>(std::stoul(cf.substr(0, hash), nullptr, 16));
    const std::string data = cf.substr(hash + 1);
    std::vector<std::uint8_t> bytes;
    for (std::size_t i = 0; i + 1 < data.size() && data[0] != 'R'; i += 2) {
      bytes.push_back(static_cast<std::uint8_t>(std::stoul(data.substr(i, 2), nullptr, 16)));
    }
    ++by_id[id];
    if (id == 0x080) {
      ++syncs;
      if (bytes.size() != 1) {
        fail("SYNC without its counter byte: " + cf);
      } else {
        const int c = bytes[0];
        if (last_counter >= 0 && c != (last_counter == 240 ? 1 : last_counter + 1)) ++sync_gaps;
        last_counter = c;
      }
    } else if (id == 0x000 && bytes.size() == 2 && bytes[0] == 0x01) {
      nmt_start = true;
    } else if (id >= 0x201 && id <= 0x27F && bytes.size() >= 6) {
      wire_targets[static_cast<int>(id - 0x200)].push_back(gantry::can::get_i32(&bytes[2]));
    }
  }
  std::printf("e2e check: candump saw %llu SYNCs (master sent %llu), %llu counter gaps\n",
              static_cast<unsigned long long>(syncs), static_cast<unsigned long long>(syncs_sent),
              static_cast<unsigned long long>(sync_gaps));
  if (syncs == 0 || syncs != syncs_sent) fail("candump's SYNC count differs from the master's");
  if (sync_gaps != 0) fail("the SYNC counter has gaps on the wire");
  if (!nmt_start) fail("candump saw no NMT start");
  for (int node : a.nodes) {
    for (std::uint32_t base : {0x580u, 0x600u, 0x700u, 0x180u, 0x200u}) {
      if (by_id[base + static_cast<std::uint32_t>(node)] == 0) {
        char msg[80];
        std::snprintf(msg, sizeof msg, "candump saw no frame 0x%03X for node %d", base + node,
                      node);
        fail(msg);
      }
    }
    // The streamed ramp must appear on the wire as a contiguous run of RPDO1 targets.
    const auto& s = sent[node];
    const auto& w = wire_targets[node];
    auto at = std::search(w.begin(), w.end(), s.begin(), s.end());
    if (s.empty() || at == w.end()) {
      fail("node " + std::to_string(node) + ": the streamed targets are not on the wire in order");
    }
  }
  if (failures == 0) std::printf("e2e check: PASS\n");
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (!parse(argc, argv, &a)) {
    std::fprintf(stderr,
                 "usage: %s run --interface IF --nodes 1,2,3 --cycles N --period-us P --sent FILE\n"
                 "       %s check --nodes 1,2,3 --sent FILE --record FILE --dump FILE\n",
                 argv[0], argv[0]);
    return 2;
  }
  return a.mode == "run" ? run(a) : check(a);
}
