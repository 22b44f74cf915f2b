#include "gantry/sim/network.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

namespace gantry::sim {

Network::Network(const std::vector<DriveConfig>& configs) {
  drives_.reserve(configs.size());
  for (const DriveConfig& c : configs) drives_.push_back(std::make_unique<Drive>(c));
}

void Network::start(std::int64_t now_ns, can::FrameSink& out) {
  start_ns_ = now_ns;
  power_.assign(drives_.size(), {});
  for (std::size_t i = 0; i < drives_.size(); ++i) {
    const DriveConfig& c = drives_[i]->config();
    power_[i].on = c.power_on_ns > 0;
    power_[i].off = c.power_off_ns >= 0;
    power_[i].back = power_[i].off && c.power_off_for_ns >= 0;
    if (c.power_on_ns == 0) drives_[i]->start(now_ns, out);
  }
  apply_power(now_ns, out);
}

std::int64_t Network::next_power_switch(std::size_t i) const {
  std::int64_t t = std::numeric_limits<std::int64_t>::max();
  if (i >= power_.size()) return t;
  const DriveConfig& c = drives_[i]->config();
  if (power_[i].on) t = std::min(t, start_ns_ + c.power_on_ns);
  if (power_[i].off) t = std::min(t, start_ns_ + c.power_off_ns);
  if (power_[i].back) t = std::min(t, start_ns_ + c.power_off_ns + c.power_off_for_ns);
  return t;
}

void Network::apply_power(std::int64_t now_ns, can::FrameSink& out) {
  for (std::size_t i = 0; i < power_.size(); ++i) {
    const DriveConfig& c = drives_[i]->config();
    const std::int64_t t = now_ns - start_ns_;
    PowerPlan& p = power_[i];
    if (p.on && t >= c.power_on_ns) {
      p.on = false;
      drives_[i]->power_on(now_ns, out);
    }
    if (p.off && t >= c.power_off_ns) {
      p.off = false;
      drives_[i]->power_off();
    }
    if (!p.off && p.back && t >= c.power_off_ns + c.power_off_for_ns) {
      p.back = false;
      drives_[i]->power_on(now_ns, out);
    }
  }
}

void Network::handle(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out) {
  apply_power(now_ns, out);
  for (auto& d : drives_) d->handle(frame, now_ns, out);
}

void Network::advance(std::int64_t now_ns, can::FrameSink& out) {
  apply_power(now_ns, out);
  for (auto& d : drives_) d->advance(now_ns, out);
}

std::int64_t Network::next_deadline_ns() const {
  std::int64_t t = std::numeric_limits<std::int64_t>::max();
  for (std::size_t i = 0; i < drives_.size(); ++i) {
    t = std::min({t, drives_[i]->next_deadline_ns(), next_power_switch(i)});
  }
  return t;
}

Drive* Network::find(std::uint8_t node_id) {
  for (auto& d : drives_) {
    if (d->node_id() == node_id) return d.get();
  }
  return nullptr;
}

std::vector<SetpointSample> Network::merged_record() const {
  std::vector<SetpointSample> all;
  std::size_t n = 0;
  for (const auto& d : drives_) n += d->record().samples().size();
  all.reserve(n);
  for (const auto& d : drives_) {
    const auto& s = d->record().samples();
    all.insert(all.end(), s.begin(), s.end());
  }
  std::stable_sort(all.begin(), all.end(), [](const SetpointSample& a, const SetpointSample& b) {
    return a.time_ns != b.time_ns ? a.time_ns < b.time_ns : a.node < b.node;
  });
  return all;
}

namespace {

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() &&
           (line[i] == ' ' || line[i] == '\t' || line[i] == '\r' || line[i] == '\n')) {
      ++i;
    }
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r' &&
           line[j] != '\n') {
      ++j;
    }
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

// Unsigned integer, decimal or 0x-prefixed hexadecimal.
bool parse_uint(std::string_view s, std::uint64_t max, std::uint64_t* out) {
  int base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    s.remove_prefix(2);
    base = 16;
  }
  std::uint64_t v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, base);
  if (ec != std::errc() || p != s.data() + s.size() || s.empty() || v > max) return false;
  *out = v;
  return true;
}

bool parse_on_off(std::string_view s, bool* on) {
  if (s == "on" || s == "1" || s == "true") {
    *on = true;
    return true;
  }
  if (s == "off" || s == "0" || s == "false") {
    *on = false;
    return true;
  }
  return false;
}

std::string hex(std::uint64_t v, int width) {
  std::ostringstream os;
  os << "0x" << std::hex;
  os.width(width);
  os.fill('0');
  os << v;
  return os.str();
}

std::string describe(const Drive& d) {
  std::ostringstream os;
  const FaultInjection& f = d.injected_faults();
  os << "node " << int{d.node_id()} << ": nmt " << to_string(d.nmt_state()) << ", "
     << to_string(d.state()) << ", statusword " << hex(d.statusword(), 4) << ", target "
     << d.target_position() << ", actual " << d.actual_position() << ", syncs " << d.sync_count()
     << ", setpoints " << d.record().samples().size();
  if (d.error_code() != 0) os << ", error " << hex(d.error_code(), 4);
  if (!d.powered()) os << ", power off";
  if (f.silent) os << ", silent";
  if (f.heartbeat_stopped) os << ", heartbeat stopped";
  if (f.tpdo_dropped) os << ", tpdo dropped";
  if (f.sdo_delay_ns) os << ", sdo delay " << f.sdo_delay_ns / 1'000'000 << " ms";
  if (f.sdo_abort_code) os << ", sdo abort " << hex(f.sdo_abort_code, 8);
  if (f.slip_mm_per_s != 0.0) os << ", slip " << f.slip_mm_per_s << " mm/s";
  return os.str();
}

constexpr const char* kHelp =
    "commands: status | help | <node|all> silent on|off | <node|all> heartbeat on|off | "
    "<node|all> tpdo on|off | <node|all> sdo-delay <ms> | <node|all> sdo-abort <code>|off | "
    "<node|all> fault [emcy code] | <node|all> slip <mm/s> | <node|all> clear | "
    "<node|all> power on|off";

}  // namespace

Result<std::vector<std::uint8_t>> parse_node_list(std::string_view text) {
  std::vector<std::uint8_t> nodes;
  std::size_t i = 0;
  while (i <= text.size()) {
    std::size_t j = text.find(',', i);
    if (j == std::string_view::npos) j = text.size();
    const std::string_view item = text.substr(i, j - i);
    std::uint64_t v = 0;
    if (!parse_uint(item, 127, &v) || v == 0) {
      return Error{ErrorCode::kBadInput,
                   "bad node id '" + std::string(item) + "' (expected 1..127)"};
    }
    if (std::find(nodes.begin(), nodes.end(), v) != nodes.end()) {
      return Error{ErrorCode::kBadInput, "node id " + std::to_string(v) + " given twice"};
    }
    nodes.push_back(static_cast<std::uint8_t>(v));
    i = j + 1;
  }
  return nodes;
}

std::string run_control_command(Network& network, std::string_view line, std::int64_t now_ns,
                                can::FrameSink& out) {
  const std::vector<std::string_view> w = split_words(line);
  if (w.empty()) return "error: empty command";
  if (w[0] == "help") return std::string("ok ") + kHelp;
  if (w[0] == "status") {
    std::string s = "ok";
    for (const auto& d : network.drives()) s += "\n" + describe(*d);
    return s;
  }
  std::vector<Drive*> targets;
  if (w[0] == "all") {
    for (auto& d : network.drives()) targets.push_back(d.get());
  } else {
    std::uint64_t node = 0;
    Drive* d =
        parse_uint(w[0], 127, &node) ? network.find(static_cast<std::uint8_t>(node)) : nullptr;
    if (d == nullptr) return "error: no simulated node '" + std::string(w[0]) + "'";
    targets.push_back(d);
  }
  if (w.size() < 2) return "error: missing command after node";
  const std::string_view cmd = w[1];
  const std::string_view arg = w.size() > 2 ? w[2] : std::string_view{};
  if (w.size() > 3 || (w.size() > 2 && cmd == "clear")) return "error: too many arguments";
  bool on = false;
  std::uint64_t v = 0;
  if (cmd == "power") {
    if (!parse_on_off(arg, &on)) return "error: power needs on or off";
    for (Drive* d : targets) {
      if (!on) {
        d->power_off();
      } else if (!d->powered()) {
        d->power_on(now_ns, out);
      }
    }
  } else if (cmd == "silent" || cmd == "heartbeat" || cmd == "tpdo") {
    if (!parse_on_off(arg, &on)) return "error: " + std::string(cmd) + " needs on or off";
    for (Drive* d : targets) {
      if (cmd == "silent") d->set_silent(on);
      if (cmd == "heartbeat") d->set_heartbeat_stopped(!on);
      if (cmd == "tpdo") d->set_tpdo_dropped(!on);
    }
  } else if (cmd == "sdo-delay") {
    if (!parse_uint(arg, 600'000, &v)) return "error: sdo-delay needs milliseconds (0..600000)";
    for (Drive* d : targets) d->set_sdo_delay_ms(static_cast<std::uint32_t>(v));
  } else if (cmd == "sdo-abort") {
    if (arg == "off") {
      v = 0;
    } else if (!parse_uint(arg, 0xFFFFFFFF, &v) || v == 0) {
      return "error: sdo-abort needs a non-zero abort code or off";
    }
    for (Drive* d : targets) d->set_sdo_abort(static_cast<std::uint32_t>(v));
  } else if (cmd == "fault") {
    v = 0x1000;  // generic error
    if (!arg.empty() && (!parse_uint(arg, 0xFFFF, &v) || v == 0)) {
      return "error: fault needs a non-zero EMCY code (16 bits)";
    }
    for (Drive* d : targets) d->inject_fault(static_cast<std::uint16_t>(v), now_ns, out);
  } else if (cmd == "slip") {
    const std::string text(arg);
    char* end = nullptr;
    const double rate = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(rate) || std::fabs(rate) > 1000.0) {
      return "error: slip needs mm/s (-1000..1000, 0 = off)";
    }
    for (Drive* d : targets) d->set_slip(rate);
  } else if (cmd == "clear") {
    for (Drive* d : targets) d->clear_injected_faults();
  } else {
    return "error: unknown command '" + std::string(cmd) + "' (try help)";
  }
  std::string reply = "ok";
  for (Drive* d : targets) reply += "\n" + describe(*d);
  return reply;
}

}  // namespace gantry::sim
