// The TOML reader of the configuration: every value is range-checked where it is read, so the
// message can name the line and the key.

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "gantry/canopen/node_boot.hpp"
#include "gantry/config/bus_load.hpp"
#include "gantry/config/config.hpp"
#include "gantry/csv.hpp"
#include "gantry/protocol/axes.hpp"
#include "gantry/protocol/ids.hpp"
#include "gantry/toml_reader.hpp"

namespace gantry::daemon::config {

namespace {

class Reader : public TomlReader {
 public:
  using TomlReader::TomlReader;

  Result<const toml::table*> section(const toml::table& root, const std::string& name,
                                     const std::set<std::string>& allowed) const {
    const toml::node* n = root.get(name);
    if (!n) return static_cast<const toml::table*>(nullptr);  // every key has a default
    const toml::table* t = n->as_table();
    if (!t) return error_at(n, name, "must be a table ([" + name + "])");
    if (Status s = check_keys(*t, name + ".", allowed); !s) return s.error();
    return t;
  }

  template <class Int>
  Status integer(const toml::table* t, const std::string& prefix, const char* key, Int& out,
                 std::int64_t lo, std::int64_t hi) const {
    if (!t) return {};
    const toml::node* n = t->get(key);
    if (!n) return {};
    const std::string k = prefix + key;
    if (!n->is_integer()) return error_at(n, k, "must be a whole number");
    const std::int64_t v = *n->value<std::int64_t>();
    if (v < lo || v > hi) {
      return error_at(n, k,
                      "must be from " + std::to_string(lo) + " to " + std::to_string(hi) +
                          ", got " + std::to_string(v));
    }
    out = static_cast<Int>(v);
    return {};
  }

  Status number(const toml::table* t, const std::string& prefix, const char* key, double& out,
                bool positive) const {
    if (!t) return {};
    const toml::node* n = t->get(key);
    if (!n) return {};
    const std::string k = prefix + key;
    auto v = n->value<double>();
    if (!(n->is_number()) || !v || !std::isfinite(*v)) return error_at(n, k, "must be a number");
    if (positive && !(*v > 0.0)) return error_at(n, k, "must be positive");
    out = *v;
    return {};
  }

  Status boolean(const toml::table* t, const std::string& prefix, const char* key,
                 bool& out) const {
    if (!t) return {};
    const toml::node* n = t->get(key);
    if (!n) return {};
    if (!n->is_boolean()) return error_at(n, prefix + key, "must be true or false");
    out = *n->value<bool>();
    return {};
  }

  Status string(const toml::table* t, const std::string& prefix, const char* key,
                std::string& out) const {
    if (!t) return {};
    const toml::node* n = t->get(key);
    if (!n) return {};
    if (!n->is_string()) return error_at(n, prefix + key, "must be a string");
    out = *n->value<std::string>();
    return {};
  }

  // A limit is a positive number (symmetric) or [min, max] with min < 0 < max.
  Status limit(const toml::table& t, const std::string& prefix, const char* key, double& lo,
               double& hi) const {
    const toml::node* n = t.get(key);
    const std::string k = prefix + key;
    if (!n) return error_at(&t, k, "missing (a positive number or [min, max] with min < 0 < max)");
    if (const toml::array* a = n->as_array()) {
      if (a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number()) {
        return error_at(n, k, "must be [min, max]");
      }
      lo = *(*a)[0].value<double>();
      hi = *(*a)[1].value<double>();
      if (!(std::isfinite(lo) && std::isfinite(hi) && lo < 0.0 && hi > 0.0)) {
        return error_at(n, k, "[min, max] needs min < 0 < max");
      }
      return {};
    }
    auto v = n->value<double>();
    if (!n->is_number() || !v || !std::isfinite(*v) || !(*v > 0.0)) {
      return error_at(n, k, "must be a positive number or [min, max] with min < 0 < max");
    }
    lo = -*v;
    hi = *v;
    return {};
  }
};

#define GANTRY_TRY(expr)           \
  do {                             \
    if (Status s_ = (expr); !s_) { \
      return s_.error();           \
    }                              \
  } while (false)

// The homing keys of one axis: what the drive is told (in counts) must fit its objects, and the
// drive's own motion stays within the axis's machine limits.
Status read_homing(const Reader& rd, const toml::table& t, const std::string& prefix,
                   AxisConfig& a) {
  AxisHoming& h = a.homing;
  const double v_max = std::min(-a.limits.v_min, a.limits.v_max);
  const double a_max = std::min(-a.limits.a_min, a.limits.a_max);
  h.speed_to_switch_mm_s = std::min(h.speed_to_switch_mm_s, v_max);
  h.acceleration_mm_s2 = std::min(h.acceleration_mm_s2, a_max);
  GANTRY_TRY(rd.integer(&t, prefix, "homing_method", h.method, 1, 37));
  if (!canopen::valid_homing_method(h.method)) {
    return rd.error_at(t.get("homing_method"), prefix + "homing_method",
                       "must be a CiA 402 homing method, 1..35 or 37 (36 is reserved)");
  }
  GANTRY_TRY(rd.number(&t, prefix, "homing_speed_to_switch", h.speed_to_switch_mm_s, true));
  h.speed_to_zero_mm_s = std::min(h.speed_to_zero_mm_s, h.speed_to_switch_mm_s);
  GANTRY_TRY(rd.number(&t, prefix, "homing_speed_to_zero", h.speed_to_zero_mm_s, true));
  GANTRY_TRY(rd.number(&t, prefix, "homing_acceleration", h.acceleration_mm_s2, true));
  GANTRY_TRY(rd.number(&t, prefix, "home_offset_mm", h.home_offset_mm, false));
  GANTRY_TRY(rd.number(&t, prefix, "homing_timeout_s", h.timeout_s, true));
  GANTRY_TRY(rd.boolean(&t, prefix, "require_homing", h.required));
  const auto at = [&](const char* key) { return t.get(key) ? t.get(key) : &t; };
  if (h.speed_to_switch_mm_s > v_max) {
    return rd.error_at(
        at("homing_speed_to_switch"), prefix + "homing_speed_to_switch",
        "must not exceed the axis's velocity limit (" + format_number(v_max) + " mm/s)");
  }
  if (h.speed_to_zero_mm_s > h.speed_to_switch_mm_s) {
    return rd.error_at(at("homing_speed_to_zero"), prefix + "homing_speed_to_zero",
                       "must not exceed homing_speed_to_switch (" +
                           format_number(h.speed_to_switch_mm_s) + " mm/s)");
  }
  if (h.acceleration_mm_s2 > a_max) {
    return rd.error_at(
        at("homing_acceleration"), prefix + "homing_acceleration",
        "must not exceed the axis's acceleration limit (" + format_number(a_max) + " mm/s^2)");
  }
  const double cpm = a.scale.counts_per_mm;
  if (h.speed_to_switch_mm_s * cpm > 4294967295.0 || h.acceleration_mm_s2 * cpm > 4294967295.0) {
    return rd.error_at(&t, prefix + "homing_speed_to_switch/homing_acceleration",
                       "do not fit the drive's 32-bit objects (0x6099, 0x609A) with this scale");
  }
  if (!a.scale.to_counts(h.home_offset_mm)) {
    return rd.error_at(at("home_offset_mm"), prefix + "home_offset_mm",
                       "does not fit the drive's 32-bit home offset (0x607C) with this scale");
  }
  if (h.timeout_s > 3600.0) {
    return rd.error_at(at("homing_timeout_s"), prefix + "homing_timeout_s",
                       "must be at most 3600 s");
  }
  return {};
}

// `drives = [first, second]`: a dual-drive (gantry) axis, its two drives' node ids and the skew
// window they are supervised against. One entry is the same as node_id; more than two is refused.
Status read_axis_drives(const Reader& rd, const toml::table& t, const std::string& prefix,
                        AxisConfig& a) {
  const toml::node* n = t.get("drives");
  if (!n) {
    if (t.contains("skew_window_mm")) {
      return rd.error_at(t.get("skew_window_mm"), prefix + "skew_window_mm",
                         "only for a dual-drive axis (drives = [first, second])");
    }
    return {};
  }
  const toml::array* list = n->as_array();
  if (!list || list->empty()) {
    return rd.error_at(n, prefix + "drives", "must be a list of 1 or 2 node ids, e.g. [1, 4]");
  }
  if (list->size() > 2) {
    return rd.error_at(n, prefix + "drives",
                       "an axis has 1 or 2 drives, got " + std::to_string(list->size()));
  }
  std::uint8_t ids[2] = {0, 0};
  for (std::size_t i = 0; i < list->size(); ++i) {
    const toml::node& item = *list->get(i);
    const auto v = item.value<std::int64_t>();
    if (!item.is_integer() || !v || *v < 1 || *v > 127) {
      return rd.error_at(&item, prefix + "drives", "must list node ids 1..127");
    }
    ids[i] = static_cast<std::uint8_t>(*v);
  }
  if (ids[0] == ids[1]) {
    return rd.error_at(n, prefix + "drives", "node " + std::to_string(ids[0]) + " is listed twice");
  }
  a.node_id = ids[0];
  a.second_node = ids[1];
  if (a.second_node == 0) {
    if (t.contains("skew_window_mm")) {
      return rd.error_at(t.get("skew_window_mm"), prefix + "skew_window_mm",
                         "only for a dual-drive axis (drives = [first, second])");
    }
    return {};
  }
  if (!t.contains("skew_window_mm")) {
    return rd.error_at(n, prefix + "skew_window_mm",
                       "missing: a dual-drive axis needs the skew its two drives may have (mm)");
  }
  return rd.number(&t, prefix, "skew_window_mm", a.skew_window_mm, true);
}

Result<AxisConfig> read_axis(const Reader& rd, const toml::table& axes, const char* name) {
  const std::string prefix = std::string("axes.") + name + ".";
  const toml::node* n = axes.get(name);
  if (!n) return rd.error_at(&axes, std::string("axes.") + name, "missing");
  const toml::table* t = n->as_table();
  if (!t) return rd.error_at(n, std::string("axes.") + name, "must be a table");
  GANTRY_TRY(rd.check_keys(
      *t, prefix,
      {"node_id", "drives", "skew_window_mm", "counts_per_mm", "sign", "offset_counts", "min_mm",
       "max_mm", "velocity", "acceleration", "jerk", "homing_method", "homing_speed_to_switch",
       "homing_speed_to_zero", "homing_acceleration", "home_offset_mm", "homing_timeout_s",
       "require_homing", "modes"}));
  if (t->contains("node_id") && t->contains("drives")) {
    return rd.error_at(t->get("drives"), prefix + "drives",
                       "give node_id (one drive) or drives = [first, second], not both");
  }
  if (!t->contains("node_id") && !t->contains("drives")) {
    return rd.error_at(t, prefix + "node_id",
                       "missing (node_id = N, or drives = [first, second] for a dual-drive axis)");
  }
  for (const char* required : {"counts_per_mm", "min_mm", "max_mm"}) {
    if (!t->contains(required)) return rd.error_at(t, prefix + required, "missing");
  }
  AxisConfig a;
  a.name = name;
  GANTRY_TRY(rd.integer(t, prefix, "node_id", a.node_id, 1, 127));
  GANTRY_TRY(read_axis_drives(rd, *t, prefix, a));
  GANTRY_TRY(rd.number(t, prefix, "counts_per_mm", a.scale.counts_per_mm, true));
  GANTRY_TRY(rd.integer(t, prefix, "sign", a.scale.sign, -1, 1));
  if (a.scale.sign == 0) return rd.error_at(t->get("sign"), prefix + "sign", "must be 1 or -1");
  GANTRY_TRY(rd.integer(t, prefix, "offset_counts", a.scale.offset_counts, INT32_MIN, INT32_MAX));
  a.second_scale = a.scale;  // until [drives.<second>] says otherwise
  GANTRY_TRY(rd.number(t, prefix, "min_mm", a.min_mm, false));
  GANTRY_TRY(rd.number(t, prefix, "max_mm", a.max_mm, false));
  if (!(a.min_mm < a.max_mm)) {
    return rd.error_at(t->get("max_mm"), prefix + "max_mm", "must be greater than min_mm");
  }
  // The soft limits must map to drive counts (0x607A is an int32).
  if (!a.scale.to_counts(a.min_mm) || !a.scale.to_counts(a.max_mm)) {
    return rd.error_at(t->get("max_mm"), prefix + "min_mm/max_mm",
                       "the workspace does not fit the drive's 32-bit position with this scale");
  }
  GANTRY_TRY(rd.limit(*t, prefix, "velocity", a.limits.v_min, a.limits.v_max));
  GANTRY_TRY(rd.limit(*t, prefix, "acceleration", a.limits.a_min, a.limits.a_max));
  GANTRY_TRY(rd.limit(*t, prefix, "jerk", a.limits.j_min, a.limits.j_max));
  GANTRY_TRY(read_homing(rd, *t, prefix, a));
  return a;
}

// [axes.<name>] modes = [{frequency = .., damping = ..}, ...] (or [[axes.<name>.modes]] tables:
// the same TOML): the axis's structural modes. A mode at or above half the cycle's frequency is
// refused: the setpoints cannot shape the motion at that frequency, so the constraint would only
// cost time.
Status read_axis_modes(const Reader& rd, const toml::table& t, const std::string& prefix,
                       std::uint32_t cycle_period_us, int axis, AxisConfig& a) {
  const toml::node* n = t.get("modes");
  if (!n) return {};
  const std::string key = prefix + "modes";
  const toml::array* arr = n->as_array();
  if (!arr || !arr->is_array_of_tables()) {
    return rd.error_at(n, key,
                       "must be an array of tables: modes = [{frequency = 4.0, damping = 0.02}] "
                       "or [[" +
                           key + "]] tables");
  }
  const double nyquist_hz = 0.5e6 / cycle_period_us;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::table& m = *(*arr)[i].as_table();
    const std::string k = key + "[" + std::to_string(i) + "]";
    GANTRY_TRY(rd.check_keys(m, k + ".", {"frequency", "damping", "robust", "band"}));
    for (const char* required : {"frequency", "damping"}) {
      if (!m.contains(required)) {
        return rd.error_at(&m, k + "." + required,
                           std::string("missing (") +
                               (required[0] == 'f' ? "the natural frequency [Hz]"
                                                   : "the damping ratio, within [0, 1)") +
                               ")");
      }
    }
    VibrationMode mode;
    mode.axes = {axis};
    GANTRY_TRY(rd.number(&m, k + ".", "frequency", mode.frequency_hz, true));
    if (!(mode.frequency_hz < nyquist_hz)) {
      return rd.error_at(m.get("frequency"), k + ".frequency",
                         "must be below half the cycle's frequency (" + format_number(nyquist_hz) +
                             " Hz at cycle.period_us " + std::to_string(cycle_period_us) +
                             "): the setpoints cannot shape the motion above it");
    }
    GANTRY_TRY(rd.number(&m, k + ".", "damping", mode.damping, false));
    if (!(mode.damping >= 0.0 && mode.damping < 1.0)) {
      return rd.error_at(
          m.get("damping"), k + ".damping",
          "must be a damping ratio within [0, 1), got " + format_number(mode.damping));
    }
    if (const toml::node* r = m.get("robust")) {
      if (!r->is_boolean()) return rd.error_at(r, k + ".robust", "must be true or false");
      mode.robust = *r->value<bool>();
    }
    if (m.contains("band")) {
      GANTRY_TRY(rd.number(&m, k + ".", "band", mode.band, true));
      if (!(mode.band < 0.5)) {
        return rd.error_at(m.get("band"), k + ".band",
                           "must be a relative half-width within (0, 0.5): 0.1 is +-10 %, got " +
                               format_number(mode.band));
      }
    }
    a.modes.push_back(std::move(mode));
  }
  return {};
}

// [access]: what the bus may do, and the local control socket (docs/security.md).
Status read_access(const Reader& rd, const toml::table& root, Config& c) {
  auto acc = rd.section(root, "access", {"bus_commands", "control_socket", "control_group"});
  if (!acc) return acc.error();
  const toml::table* t = acc.value();
  if (!t) return {};
  if (const toml::node* n = t->get("bus_commands")) {
    const toml::array* list = n->as_array();
    if (!list) return rd.error_at(n, "access.bus_commands", "must be a list of command names");
    c.bus_access.listed.fill(false);
    for (const toml::node& item : *list) {
      const auto name = item.value<std::string>();
      if (!item.is_string() || !name) {
        return rd.error_at(&item, "access.bus_commands", "must list command names as strings");
      }
      const auto cmd = protocol::parse_bus_command(*name);
      if (!cmd) {
        return rd.error_at(
            &item, "access.bus_commands",
            "unknown command \"" + *name + "\" (job, start, stop, abort, reset, status, power)");
      }
      if (c.bus_access.listed[static_cast<int>(*cmd)]) {
        return rd.error_at(&item, "access.bus_commands", "\"" + *name + "\" is listed twice");
      }
      c.bus_access.listed[static_cast<int>(*cmd)] = true;
    }
  }
  GANTRY_TRY(rd.string(t, "access.", "control_socket", c.control_socket));
  // sockaddr_un holds 107 characters and a NUL.
  if (!c.control_socket.empty() &&
      (c.control_socket.front() != '/' || c.control_socket.size() > 107)) {
    return rd.error_at(t->get("control_socket"), "access.control_socket",
                       "must be an absolute path of at most 107 characters, or \"\" for none");
  }
  GANTRY_TRY(rd.string(t, "access.", "control_group", c.control_group));
  if (c.control_group.empty() || c.control_group.size() > 32) {
    return rd.error_at(t->get("control_group"), "access.control_group",
                       "must be a group name (1..32 characters)");
  }
  return {};
}

// The value of a vendor write as the drive receives it: `size` bytes, two's complement when
// negative. nullopt when it does not fit.
bool fits(std::int64_t value, int size) {
  const std::int64_t span = std::int64_t{1} << (8 * size);
  return value >= -span / 2 && value < span;
}

// Objects gantryd's own boot or cycle writes: a vendor write must not change them behind the
// master's back (e.g. a controlword that enables the drive before the master does).
bool written_by_gantryd(std::uint16_t index) {
  return (index >= 0x1000 && index <= 0x1FFF) || index == 0x6040 || index == 0x607A ||
         index == 0x6060 || index == 0x60C2 || index == 0x6007 || index == 0x6065 ||
         index == 0x6066;
}

Status read_vendor_write(const Reader& rd, const toml::node& n, const std::string& prefix,
                         VendorWriteConfig& w) {
  const toml::table* t = n.as_table();
  if (!t) return rd.error_at(&n, prefix, "must be a table ([[" + prefix + "]])");
  GANTRY_TRY(rd.check_keys(*t, prefix + ".", {"index", "subindex", "value", "size"}));
  for (const char* required : {"index", "subindex", "value"}) {
    if (!t->contains(required)) return rd.error_at(t, prefix + "." + required, "missing");
  }
  w.line = static_cast<int>(t->source().begin.line);
  GANTRY_TRY(rd.integer(t, prefix + ".", "index", w.index, 0x2000, 0x9FFF));
  GANTRY_TRY(rd.integer(t, prefix + ".", "subindex", w.subindex, 0, 255));
  if (written_by_gantryd(w.index)) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%04X", w.index);
    return rd.error_at(t->get("index"), prefix + ".index",
                       std::string(buf) +
                           " is written by gantryd itself (boot or cycle); a vendor write may "
                           "not change it");
  }
  GANTRY_TRY(rd.integer(t, prefix + ".", "value", w.value, INT32_MIN, UINT32_MAX));
  GANTRY_TRY(rd.integer(t, prefix + ".", "size", w.size, 1, 4));
  if (t->contains("size") && w.size == 3) {
    return rd.error_at(t->get("size"), prefix + ".size", "must be 1, 2 or 4 (bytes)");
  }
  if (w.size != 0 && !fits(w.value, w.size)) {
    return rd.error_at(
        t->get("value"), prefix + ".value",
        std::to_string(w.value) + " does not fit " + std::to_string(w.size) + " byte(s)");
  }
  return {};
}

// [drives.<node>] counts_per_mm, sign, offset_counts: the scale of the second drive of a
// dual-drive axis (the first drive's is its axis's). Its workspace and homing must fit its
// objects as the first drive's do.
Status read_second_scale(const Reader& rd, const toml::table& t, const std::string& prefix,
                         AxisConfig* axis) {
  for (const char* key : {"counts_per_mm", "sign", "offset_counts"}) {
    if (t.contains(key) && !axis) {
      return rd.error_at(t.get(key), prefix + key,
                         "only for the second drive of a dual-drive axis (the scale of an "
                         "axis's first drive is [axes.<name>]'s)");
    }
  }
  if (!axis) return {};
  canopen::AxisScale& s = axis->second_scale;
  GANTRY_TRY(rd.number(&t, prefix, "counts_per_mm", s.counts_per_mm, true));
  GANTRY_TRY(rd.integer(&t, prefix, "sign", s.sign, -1, 1));
  if (s.sign == 0) return rd.error_at(t.get("sign"), prefix + "sign", "must be 1 or -1");
  GANTRY_TRY(rd.integer(&t, prefix, "offset_counts", s.offset_counts, INT32_MIN, INT32_MAX));
  return {};
}

// The second drive's scale, whether from [drives.<node>] or the axis's: its workspace, homing
// speeds and home offset must fit its 32-bit objects.
Status check_second_scale(const Reader& rd, const toml::table& axes, const AxisConfig& a) {
  const canopen::AxisScale& s = a.second_scale;
  const toml::node* where = axes.get(a.name)->as_table()->get("drives");
  const std::string key = "axes." + a.name + ".drives";
  const std::string who = "node " + std::to_string(a.second_node) + " (the second drive): ";
  if (!s.to_counts(a.min_mm) || !s.to_counts(a.max_mm)) {
    return rd.error_at(where, key,
                       who +
                           "the workspace does not fit the drive's 32-bit position with its "
                           "scale");
  }
  const AxisHoming& h = a.homing;
  if (h.speed_to_switch_mm_s * s.counts_per_mm > 4294967295.0 ||
      h.acceleration_mm_s2 * s.counts_per_mm > 4294967295.0 || !s.to_counts(h.home_offset_mm)) {
    return rd.error_at(where, key,
                       who +
                           "the homing speeds, acceleration or home offset do not fit the "
                           "drive's 32-bit objects (0x6099, 0x609A, 0x607C) with its scale");
  }
  return {};
}

// [drives.<node>]: the drive's EDS and its vendor writes. The node must be one of the axes'.
Status read_drives(const Reader& rd, const toml::table& root, Config& c) {
  const toml::node* n = root.get("drives");
  if (!n) return {};
  const toml::table* drives = n->as_table();
  if (!drives) return rd.error_at(n, "drives", "must be a table ([drives.<node id>])");
  for (const auto& [k, v] : *drives) {
    const std::string key(k.str());
    const std::string prefix = "drives." + key;
    DriveFileConfig d;
    char* end = nullptr;
    const long id = std::strtol(key.c_str(), &end, 10);
    if (key.empty() || *end != '\0' || id < 1 || id > 127 || key[0] == '0') {
      return rd.error_at(&v, prefix, "the key must be a node id 1..127 (e.g. [drives.2])");
    }
    d.node_id = static_cast<std::uint8_t>(id);
    std::string axes;
    bool known = false;
    AxisConfig* second_of = nullptr;  // the axis this node is the second drive of
    for (auto& a : c.axes) {
      known = known || a.node_id == d.node_id || a.second_node == d.node_id;
      if (a.second_node == d.node_id) second_of = &a;
      axes += (axes.empty() ? "" : ", ") + std::to_string(a.node_id) + " (" + a.name + ")";
      if (a.second_node != 0) {
        axes += ", " + std::to_string(a.second_node) + " (" + a.name + ")";
      }
    }
    if (!known) {
      return rd.error_at(&v, prefix, "node " + key + " is none of the axes' node ids: " + axes);
    }
    const toml::table* t = v.as_table();
    if (!t) return rd.error_at(&v, prefix, "must be a table");
    d.line = static_cast<int>(t->source().begin.line);
    GANTRY_TRY(
        rd.check_keys(*t, prefix + ".", {"eds", "sdo", "counts_per_mm", "sign", "offset_counts"}));
    GANTRY_TRY(read_second_scale(rd, *t, prefix + ".", second_of));
    GANTRY_TRY(rd.string(t, prefix + ".", "eds", d.eds));
    if (t->contains("eds")) {
      if (d.eds.empty()) return rd.error_at(t->get("eds"), prefix + ".eds", "must be a path");
      const std::filesystem::path p(d.eds);
      if (p.is_relative()) {
        d.eds = (std::filesystem::path(c.source).parent_path() / p).lexically_normal().string();
      }
    }
    if (const toml::node* sdo = t->get("sdo")) {
      const toml::array* list = sdo->as_array();
      if (!list)
        return rd.error_at(sdo, prefix + ".sdo",
                           "must be a list of tables ([[" + prefix + ".sdo]])");
      for (const toml::node& item : *list) {
        VendorWriteConfig w;
        GANTRY_TRY(read_vendor_write(rd, item, prefix + ".sdo", w));
        if (w.size == 0 && d.eds.empty()) {
          return rd.error_at(
              &item, prefix + ".sdo.size",
              "missing: node " + key + " has no EDS (" + prefix + ".eds) to take the size from");
        }
        d.sdo.push_back(w);
      }
    }
    c.drives.push_back(std::move(d));
  }
  return {};
}

}  // namespace

const DriveFileConfig* Config::drive(std::uint8_t node_id) const {
  for (const auto& d : drives) {
    if (d.node_id == node_id) return &d;
  }
  return nullptr;
}

protocol::MachineEnvelope Config::machine() const {
  protocol::MachineEnvelope m;
  for (const auto& a : axes) {
    m.workspace_min.push_back(a.min_mm);
    m.workspace_max.push_back(a.max_mm);
    m.limits.axes.push_back(a.limits);
  }
  m.caps.max_points = max_job_points;
  m.caps.max_segments = max_job_segments;
  m.caps.max_duration_s = max_job_duration_s;
  return m;
}

std::vector<BusDrive> Config::bus_drives() const {
  std::vector<BusDrive> v;
  for (int a = 0; a < static_cast<int>(axes.size()); ++a) {
    v.push_back({axes[a].node_id, a, axes[a].scale, false});
  }
  for (int a = 0; a < static_cast<int>(axes.size()); ++a) {
    if (axes[a].second_node != 0) v.push_back({axes[a].second_node, a, axes[a].second_scale, true});
  }
  return v;
}

canopen::HomingSetup Config::homing_setup(int axis) const {
  return homing_setup(axis, axes[axis].scale);
}

canopen::HomingSetup Config::homing_setup(int axis, const canopen::AxisScale& scale) const {
  const AxisConfig& a = axes[axis];
  const AxisHoming& h = a.homing;
  const double cpm = scale.counts_per_mm;
  canopen::HomingSetup s;
  s.method = static_cast<std::int8_t>(h.method);
  s.speed_to_switch = static_cast<std::uint32_t>(std::llround(h.speed_to_switch_mm_s * cpm));
  s.speed_to_zero = static_cast<std::uint32_t>(std::llround(h.speed_to_zero_mm_s * cpm));
  s.acceleration = static_cast<std::uint32_t>(std::llround(h.acceleration_mm_s2 * cpm));
  s.home_offset = scale.to_counts(h.home_offset_mm).value_or(0);
  s.timeout_ns = static_cast<std::int64_t>(h.timeout_s * 1e9);
  return s;
}

std::vector<VibrationMode> Config::vibration_modes() const {
  std::vector<VibrationMode> out;
  for (const AxisConfig& a : axes) out.insert(out.end(), a.modes.begin(), a.modes.end());
  return out;
}

std::uint8_t Config::homing_required_mask() const {
  std::uint8_t m = 0;
  for (std::size_t i = 0; i < axes.size() && i < 8; ++i) {
    if (axes[i].homing.required) m = static_cast<std::uint8_t>(m | (1u << i));
  }
  return m;
}

std::uint32_t Config::following_error_counts(int axis) const {
  return following_error_counts(axes[axis].scale);
}

std::uint32_t Config::following_error_counts(const canopen::AxisScale& scale) const {
  const double c = std::ceil(following_error_mm * scale.counts_per_mm);
  // Two tiny positive factors can underflow to 0, and a window of 0 counts would fault at the
  // first step; 0xFFFFFFFF in 0x6065 switches supervision off, which no window size may mean.
  if (!(c >= 1.0)) return 1;
  return c >= 4294967294.0 ? 0xFFFFFFFEu : static_cast<std::uint32_t>(c);
}

motion::AxisGroupSettings axis_group_settings(const Config& c) {
  motion::AxisGroupSettings s;
  s.ids.base = c.protocol_base_id;
  s.bus_access = c.bus_access;
  s.bus_access.jobs = c.bus_jobs;
  s.assembler.machine = c.machine();
  s.assembler.jerk_ramp = c.jerk_ramp;
  s.assembler.suppress_modes = c.vibration_modes();
  s.assembler.residual_tolerance = c.residual_tolerance;
  s.assembler.windowing = c.windowing;
  s.assembler.windowed_budget = c.windowed_budget;
  s.queue_length = c.job_queue;
  s.homing_required = c.homing_required_mask();
  return s;
}

Result<Loaded> parse_config(std::string_view text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    return Error{
        gantry::ErrorCode::kBadInput,
        source + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description())};
  }
  Reader rd(source);
  GANTRY_TRY(rd.check_keys(root, "",
                           {"can", "cycle", "protocol", "canopen", "heartbeat", "supervision",
                            "planning", "axes", "access", "drives", "trace", "jog"}));
  Loaded out;
  Config& c = out.config;
  c.source = source;

  auto can = rd.section(root, "can", {"interface", "bitrate"});
  if (!can) return can.error();
  GANTRY_TRY(rd.string(can.value(), "can.", "interface", c.interface));
  if (c.interface.empty() || c.interface.size() > 15) {
    return rd.error_at(can.value() ? can.value()->get("interface") : nullptr, "can.interface",
                       "must be a network interface name (1..15 characters) or \"inprocess\"");
  }
  GANTRY_TRY(rd.integer(can.value(), "can.", "bitrate", c.bitrate, 10'000, 1'000'000));

  auto cycle = rd.section(root, "cycle",
                          {"period_us", "rt_priority", "rt_cpu", "ring_slots",
                           "overrun_fault_cycles", "max_late_us", "require_realtime", "lead_ms"});
  if (!cycle) return cycle.error();
  GANTRY_TRY(rd.integer(cycle.value(), "cycle.", "period_us", c.cycle_period_us, 250, 100'000));
  if (!canopen::interpolation_period(c.cycle_period_us)) {
    return rd.error_at(cycle.value()->get("period_us"), "cycle.period_us",
                       "cannot be written to the drives' 0x60C2 (units 1..255 times a power of ten "
                       "of seconds)");
  }
  GANTRY_TRY(rd.integer(cycle.value(), "cycle.", "rt_priority", c.rt_priority, 1, 99));
  GANTRY_TRY(rd.integer(cycle.value(), "cycle.", "rt_cpu", c.rt_cpu, -1, 1023));
  GANTRY_TRY(rd.integer(cycle.value(), "cycle.", "ring_slots", c.ring_slots, 16, 1 << 20));
  GANTRY_TRY(rd.integer(cycle.value(), "cycle.", "overrun_fault_cycles", c.overrun_fault_cycles, 0,
                        100'000));
  GANTRY_TRY(rd.integer(cycle.value(), "cycle.", "max_late_us", c.max_late_us, 0, 60'000'000));
  GANTRY_TRY(rd.boolean(cycle.value(), "cycle.", "require_realtime", c.require_realtime));
  GANTRY_TRY(rd.integer(cycle.value(), "cycle.", "lead_ms", c.lead_ms, 10, 60'000));

  auto proto = rd.section(root, "protocol",
                          {"base_id", "status_period_ms", "bus_jobs", "max_job_points", "job_queue",
                           "max_job_segments", "max_job_duration_s"});
  if (!proto) return proto.error();
  GANTRY_TRY(rd.integer(proto.value(), "protocol.", "base_id", c.protocol_base_id,
                        protocol::kFreeRangeFirst, protocol::kFreeRangeLast - 1));
  GANTRY_TRY(
      rd.integer(proto.value(), "protocol.", "status_period_ms", c.status_period_ms, 10, 60'000));
  GANTRY_TRY(rd.boolean(proto.value(), "protocol.", "bus_jobs", c.bus_jobs));
  // A bus job announces at most 65535 points (its u16 field); job files may hold more.
  GANTRY_TRY(
      rd.integer(proto.value(), "protocol.", "max_job_points", c.max_job_points, 4, 1'000'000));
  GANTRY_TRY(rd.integer(proto.value(), "protocol.", "job_queue", c.job_queue, 0, 255));
  // Memory grows with the segments a job lays out (about 200 bytes each, docs/configuration.md);
  // the duration stays below what the setpoint index and the elapsed-time fields hold.
  GANTRY_TRY(rd.integer(proto.value(), "protocol.", "max_job_segments", c.max_job_segments, 1,
                        10'000'000));
  if (c.max_job_segments < c.max_job_points - 1) {
    return rd.error_at(proto.value()->get("max_job_segments"), "protocol.max_job_segments",
                       "must allow a job of max_job_points (" + std::to_string(c.max_job_points) +
                           " via points: " + std::to_string(c.max_job_points - 1) +
                           " segments), got " + std::to_string(c.max_job_segments));
  }
  GANTRY_TRY(rd.integer(proto.value(), "protocol.", "max_job_duration_s", c.max_job_duration_s, 1,
                        1'000'000));

  auto planning = rd.section(root, "planning",
                             {"jerk_ramp", "residual_tolerance", "windowed", "windowed_budget"});
  if (!planning) return planning.error();
  GANTRY_TRY(rd.number(planning.value(), "planning.", "jerk_ramp", c.jerk_ramp, true));
  if (c.jerk_ramp > 0.25) {
    return rd.error_at(planning.value()->get("jerk_ramp"), "planning.jerk_ramp",
                       "must be within (0, 0.25] (a fraction of the jerk-limited optimum)");
  }
  GANTRY_TRY(
      rd.number(planning.value(), "planning.", "residual_tolerance", c.residual_tolerance, true));
  if (planning.value()) {
    if (const toml::node* n = planning.value()->get("windowed")) {
      // "on" would refuse every job it cannot window (a 2-point move, say): a job file's choice.
      const auto v = n->value<std::string>();
      const auto mode = v ? parse_windowing(*v) : std::nullopt;
      if (!mode || *mode == PlanOptions::Windowing::kOn) {
        return rd.error_at(n, "planning.windowed", "must be \"auto\" or \"off\"");
      }
      c.windowing = *mode;
    }
  }
  GANTRY_TRY(rd.integer(planning.value(), "planning.", "windowed_budget", c.windowed_budget, 0,
                        kMaxWindowedBudget));

  auto co = rd.section(root, "canopen", {"master_node_id", "boot_retry_ms", "boot_retry_max_ms"});
  if (!co) return co.error();
  GANTRY_TRY(rd.integer(co.value(), "canopen.", "master_node_id", c.master_node_id, 1, 127));
  GANTRY_TRY(rd.integer(co.value(), "canopen.", "boot_retry_ms", c.boot_retry_ms, 0, 60'000));
  if (c.boot_retry_max_ms < c.boot_retry_ms) c.boot_retry_max_ms = c.boot_retry_ms;
  GANTRY_TRY(
      rd.integer(co.value(), "canopen.", "boot_retry_max_ms", c.boot_retry_max_ms, 0, 600'000));
  if (c.boot_retry_max_ms < c.boot_retry_ms) {
    return rd.error_at(
        co.value()->get("boot_retry_max_ms"), "canopen.boot_retry_max_ms",
        "must be at least canopen.boot_retry_ms (" + std::to_string(c.boot_retry_ms) + ")");
  }

  auto hb = rd.section(root, "heartbeat",
                       {"master_producer_ms", "drive_consumer_ms", "drive_producer_ms"});
  if (!hb) return hb.error();
  GANTRY_TRY(
      rd.integer(hb.value(), "heartbeat.", "master_producer_ms", c.master_heartbeat_ms, 10, 65535));
  GANTRY_TRY(rd.integer(hb.value(), "heartbeat.", "drive_consumer_ms",
                        c.drive_consumer_heartbeat_ms, 10, 65535));
  GANTRY_TRY(rd.integer(hb.value(), "heartbeat.", "drive_producer_ms",
                        c.drive_producer_heartbeat_ms, 10, 65535));
  // A drive must allow more than one master period, or it quick-stops between two heartbeats.
  if (c.drive_consumer_heartbeat_ms <= c.master_heartbeat_ms) {
    return rd.error_at(hb.value() ? hb.value()->get("drive_consumer_ms") : nullptr,
                       "heartbeat.drive_consumer_ms",
                       "must be longer than heartbeat.master_producer_ms (" +
                           std::to_string(c.master_heartbeat_ms) + " ms)");
  }

  auto sup = rd.section(
      root, "supervision",
      {"following_error_mm", "tpdo_silence_cycles", "error_passive_ms", "underrun_fault_cycles"});
  if (!sup) return sup.error();
  GANTRY_TRY(
      rd.number(sup.value(), "supervision.", "following_error_mm", c.following_error_mm, true));
  GANTRY_TRY(rd.integer(sup.value(), "supervision.", "tpdo_silence_cycles", c.tpdo_silence_cycles,
                        1, 1000));
  GANTRY_TRY(
      rd.integer(sup.value(), "supervision.", "error_passive_ms", c.error_passive_ms, 0, 600'000));
  GANTRY_TRY(rd.integer(sup.value(), "supervision.", "underrun_fault_cycles",
                        c.underrun_fault_cycles, 1, 100'000));

  GANTRY_TRY(read_access(rd, root, c));

  // [jog]: the dead-man. Shorter than 20 ms would stop a jog between two refreshes that come in
  // time; longer than 5 s lets an axis run on that long after its sender is gone.
  auto jog = rd.section(root, "jog", {"deadman_ms"});
  if (!jog) return jog.error();
  GANTRY_TRY(rd.integer(jog.value(), "jog.", "deadman_ms", c.jog_deadman_ms, 20, 5'000));
  if (c.jog_deadman_ms * 1000 < 2 * c.cycle_period_us) {
    return rd.error_at(jog.value() ? jog.value()->get("deadman_ms") : nullptr, "jog.deadman_ms",
                       "must be at least 2 cycles of cycle.period_us (" +
                           std::to_string(c.cycle_period_us * 2 / 1000) + " ms)");
  }

  // [trace]: its rows are allocated (and locked) at start, so the bound is the memory's.
  auto trace = rd.section(root, "trace", {"cycles", "seconds", "settle_cycles"});
  if (!trace) return trace.error();
  if (trace.value() && trace.value()->get("cycles") && trace.value()->get("seconds")) {
    return rd.error_at(trace.value()->get("seconds"), "trace.seconds",
                       "give trace.cycles or trace.seconds, not both");
  }
  GANTRY_TRY(rd.integer(trace.value(), "trace.", "cycles", c.trace_cycles, 0, 2'000'000));
  GANTRY_TRY(
      rd.integer(trace.value(), "trace.", "settle_cycles", c.trace_settle_cycles, 0, 100'000));
  if (trace.value() && trace.value()->get("seconds")) {
    double seconds = 0.0;
    GANTRY_TRY(rd.number(trace.value(), "trace.", "seconds", seconds, false));
    const double cycles = std::ceil(seconds / (c.cycle_period_us * 1e-6));
    if (!(seconds >= 0.0) || cycles > 2'000'000) {
      return rd.error_at(trace.value()->get("seconds"), "trace.seconds",
                         "must be from 0 to " +
                             format_number(2'000'000 * (c.cycle_period_us * 1e-6)) +
                             " s (2000000 cycles of cycle.period_us)");
    }
    c.trace_cycles = static_cast<std::uint32_t>(cycles);
  }

  const toml::node* axes_node = root.get("axes");
  if (!axes_node)
    return Error{gantry::ErrorCode::kBadInput,
                 source + ": axes: missing (1 to " + std::to_string(protocol::kMaxAxes) +
                     " tables [axes.<name>], name one of x, y, z, a, b, c)"};
  const toml::table* axes = axes_node->as_table();
  if (!axes) return rd.error_at(axes_node, "axes", "must be a table");
  {
    const std::set<std::string> names(protocol::kAxisNames.begin(), protocol::kAxisNames.end());
    GANTRY_TRY(rd.check_keys(*axes, "axes.", names));
  }
  if (axes->empty()) {
    return rd.error_at(axes_node, "axes",
                       "no axis: give 1 to " + std::to_string(protocol::kMaxAxes) +
                           " tables [axes.<name>], name one of x, y, z, a, b, c");
  }
  // The machine's axes in the order of kAxisNames, whatever the order of their tables: axis a
  // of the job protocol, of a job file's columns and of STATUS's homed mask.
  for (std::string_view view : protocol::kAxisNames) {
    const std::string name(view);
    if (!axes->contains(name)) continue;
    auto a = read_axis(rd, *axes, name.c_str());
    if (!a) return a.error();
    GANTRY_TRY(read_axis_modes(rd, *axes->get(name)->as_table(), "axes." + name + ".",
                               c.cycle_period_us, static_cast<int>(c.axes.size()), a.value()));
    const toml::table* at = axes->get(name)->as_table();
    const bool listed = at->contains("drives");
    const toml::node* where = listed ? at->get("drives") : at->get("node_id");
    const std::string key = "axes." + name + (listed ? ".drives" : ".node_id");
    for (const std::uint8_t node : {a.value().node_id, a.value().second_node}) {
      if (node == 0) continue;
      for (const auto& other : c.axes) {
        if (other.node_id == node || other.second_node == node) {
          return rd.error_at(where, key,
                             "node " + std::to_string(node) + " is already axis " + other.name);
        }
      }
      if (node == c.master_node_id) {
        return rd.error_at(where, key,
                           (listed ? "node " + std::to_string(node) + " is" : std::string("is")) +
                               " the master's node id (canopen.master_node_id)");
      }
    }
    c.axes.push_back(std::move(a).value());
  }
  {
    std::size_t drives = 0;
    for (const auto& a : c.axes) drives += a.second_node != 0 ? 2 : 1;
    if (drives > static_cast<std::size_t>(kMaxBusDrives)) {
      return rd.error_at(axes_node, "axes",
                         std::to_string(drives) + " drives on the bus; gantryd drives at most " +
                             std::to_string(kMaxBusDrives));
    }
  }

  GANTRY_TRY(read_drives(rd, root, c));
  for (const auto& a : c.axes) {
    if (a.second_node != 0) GANTRY_TRY(check_second_scale(rd, *axes, a));
  }

  BusLoadInput in;
  in.drives = static_cast<int>(c.bus_drives().size());  // both drives of a dual-drive axis
  in.bitrate = c.bitrate;
  in.cycle_period_us = c.cycle_period_us;
  in.master_heartbeat_ms = c.master_heartbeat_ms;
  in.drive_heartbeat_ms = c.drive_producer_heartbeat_ms;
  const BusLoad load = bus_load(in);
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "a cycle needs %.0f bits (worst case) of the %.0f the bus "
                "carries in %u us at %u bit/s: %.0f %% load",
                load.bits_per_cycle, load.bits_available, static_cast<unsigned>(c.cycle_period_us),
                static_cast<unsigned>(c.bitrate), load.load * 100.0);
  const toml::node* where = cycle.value() ? cycle.value()->get("period_us") : nullptr;
  if (load.load > kBusLoadLimit) {
    return rd.error_at(where, "cycle.period_us",
                       std::string(buf) +
                           "; the bus cannot carry it (lengthen the period or "
                           "raise can.bitrate)");
  }
  // The warning is about a wire's headroom for SDO, EMCY and job frames: the in-process bus (the
  // demo) has no wire and no such limit, so a newcomer's first run is not warned about it.
  if (load.load > kBusLoadWarning && !c.inprocess()) {
    std::string w = source;
    if (where) w += ":" + std::to_string(where->source().begin.line);
    out.warnings.push_back(w + ": cycle.period_us: " + buf +
                           ", above the 70 % that leaves room for SDO, EMCY "
                           "and job traffic");
  }
  return out;
}

}  // namespace gantry::daemon::config
