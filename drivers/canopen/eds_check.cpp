#include "gantry/canopen/eds_check.hpp"

#include <cstdio>
#include <set>

#include "gantry/canopen/cia301.hpp"

namespace gantry::canopen {

namespace {

using eds::Access;

std::string object_id(std::uint16_t index, std::uint8_t sub) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%04X:%02X", index, sub);
  return b;
}

bool is_rpdo_mapping(std::uint16_t index) { return index >= 0x1600 && index <= 0x17FF; }
bool is_tpdo_mapping(std::uint16_t index) { return index >= 0x1A00 && index <= 0x1BFF; }

// "RPDO1" for 0x1600, "TPDO3" for 0x1A02.
std::string pdo_name(std::uint16_t mapping_index) {
  return is_rpdo_mapping(mapping_index) ? "RPDO" + std::to_string(mapping_index - 0x1600 + 1)
                                        : "TPDO" + std::to_string(mapping_index - 0x1A00 + 1);
}

// The step's value as the object's type reads it (sign-extended for signed types).
std::int64_t typed_value(std::uint32_t raw, std::uint8_t size, bool is_signed) {
  if (size >= 4) return is_signed ? std::int64_t{static_cast<std::int32_t>(raw)} : raw;
  const std::uint32_t mask = (1u << (8 * size)) - 1;
  const std::uint32_t v = raw & mask;
  if (is_signed && (v & (1u << (8 * size - 1))))
    return std::int64_t{v} - (std::int64_t{1} << (8 * size));
  return v;
}

class Checker {
 public:
  Checker(const eds::Eds& eds, const DriveSetup& setup) : eds_(eds), setup_(setup) {}

  std::vector<std::string> run();

 private:
  void refuse(const std::string& what) {
    const std::string line = "node " + std::to_string(setup_.node_id) + ": " + what;
    for (const auto& r : refusals_) {
      if (r == line) return;
    }
    refusals_.push_back(line);
  }
  // "0x607A:00 'Target position'"
  std::string named(std::uint16_t index, std::uint8_t sub, const eds::Object* o) const {
    return object_id(index, sub) + (o ? " '" + o->parameter_name + "'" : "");
  }
  // The object a step or a mapping entry names; refuses once per missing object.
  const eds::Object* need(std::uint16_t index, std::uint8_t sub, const std::string& user);
  // check_range false: the limit was judged already (a mapping count).
  void step(const BootStep& s, bool check_range);
  void mapping_entry(const BootStep& s);
  void mapping_count(const BootStep& s);

  const eds::Eds& eds_;
  const DriveSetup& setup_;
  std::set<std::uint16_t> missing_;  // indices refused as absent already
  std::vector<std::string> refusals_;
};

const eds::Object* Checker::need(std::uint16_t index, std::uint8_t sub, const std::string& user) {
  const eds::Object* o = eds_.find(index, sub);
  if (o) return o;
  const eds::Object* parent = eds_.find_object(index);
  if (!parent) {
    if (missing_.insert(index).second) {
      char b[8];
      std::snprintf(b, sizeof b, "0x%04X", index);
      refuse(std::string(b) + " is missing from the EDS (" + user + ")");
    }
    return nullptr;
  }
  refuse(object_id(index, sub) + " is missing from the EDS: " +
         (parent->is_variable() ? "the object '" + parent->parameter_name + "' is a VAR"
                                : "'" + parent->parameter_name + "' has no such sub-object") +
         " (" + user + ")");
  return nullptr;
}

void Checker::step(const BootStep& s, bool check_range) {
  const bool write = s.kind == BootStepKind::kWrite;
  const std::string user =
      std::string("boot step '") + s.name + "' " + (write ? "writes" : "reads") + " it";
  const eds::Object* o = need(s.index, s.subindex, user);
  if (!o || !o->access) return;
  const std::string head = named(s.index, s.subindex, o);
  const Access a = *o->access;
  if (write && !eds::writable(a)) {
    refuse(head + " is " + eds::to_string(a) + " in the EDS, boot step '" + s.name +
           "' writes it (needs rw, wo, rww or rwr)");
  } else if (!write && !eds::readable(a)) {
    refuse(head + " is " + eds::to_string(a) + " in the EDS, boot step '" + s.name +
           "' reads it (needs ro, rw, rwr, rww or const)");
  }
  const std::uint8_t size = eds::data_type_size(o->data_type);
  if (s.size != 0 && size != s.size) {
    refuse(head + " is " + eds::data_type_name(o->data_type) + " (" +
           (size ? std::to_string(size) + " bytes" : std::string("variable length")) +
           ") in the EDS, boot step '" + s.name + "' " + (write ? "writes " : "compares ") +
           std::to_string(s.size) + " bytes");
    return;
  }
  if (!write || size == 0 || !check_range) return;
  const std::int64_t v = typed_value(s.value, size, eds::data_type_signed(o->data_type));
  const bool below = o->low_limit && !o->low_limit->plus_node_id && v < o->low_limit->value;
  const bool above =
      o->high_limit && !o->high_limit->plus_node_id && v > o->high_limit->value && size < 8;
  if (below || above) {
    refuse(head + ": boot step '" + s.name + "' writes " + std::to_string(v) +
           ", outside the EDS's LowLimit..HighLimit (" +
           (o->low_limit ? std::to_string(o->low_limit->value) : std::string("-")) + ".." +
           (o->high_limit ? std::to_string(o->high_limit->value) : std::string("-")) + ")");
  }
}

void Checker::mapping_entry(const BootStep& s) {
  const auto index = static_cast<std::uint16_t>(s.value >> 16);
  const auto sub = static_cast<std::uint8_t>(s.value >> 8);
  const unsigned bits = s.value & 0xFF;
  const bool rpdo = is_rpdo_mapping(s.index);
  const std::string pdo = pdo_name(s.index);
  const eds::Object* o = need(index, sub, "the boot maps it into " + pdo);
  if (!o) return;
  const std::string head = named(index, sub, o);
  if (!o->pdo_mapping) {
    refuse(head + " is not PDO-mappable in the EDS (PDOMapping=0), the boot maps it into " + pdo);
  }
  const unsigned size_bits = 8u * eds::data_type_size(o->data_type);
  if (size_bits != bits) {
    refuse(head + " is " + eds::data_type_name(o->data_type) + " (" + std::to_string(size_bits) +
           " bits) in the EDS, the boot maps " + std::to_string(bits) + " bits of it into " + pdo);
  }
  if (!o->access) return;
  const Access a = *o->access;
  if (rpdo && !(a == Access::kRw || a == Access::kWo || a == Access::kRww)) {
    refuse(head + " is " + eds::to_string(a) + " in the EDS, the boot maps it into " + pdo +
           " (needs rw, wo or rww)");
  } else if (!rpdo &&
             !(a == Access::kRo || a == Access::kRw || a == Access::kRwr || a == Access::kConst)) {
    refuse(head + " is " + eds::to_string(a) + " in the EDS, the boot maps it into " + pdo +
           " (needs ro, rw, rwr or const)");
  }
}

void Checker::mapping_count(const BootStep& s) {
  const eds::Object* obj = eds_.find_object(s.index);
  if (!obj || s.value == 0) return;
  const std::string pdo = pdo_name(s.index);
  char head[16];
  std::snprintf(head, sizeof head, "0x%04X", s.index);
  const std::string name = std::string(head) + " '" + obj->parameter_name + "'";
  if (obj->sub_number && *obj->sub_number - 1u < s.value) {
    refuse(name + " has " + std::to_string(*obj->sub_number - 1) +
           " mapping entries in the EDS (SubNumber " + std::to_string(*obj->sub_number) +
           "), the boot maps " + std::to_string(s.value) + " into " + pdo);
  }
  const eds::Object* sub0 = eds_.find(s.index, 0);
  if (sub0 && sub0->high_limit && !sub0->high_limit->plus_node_id &&
      sub0->high_limit->value < static_cast<std::int64_t>(s.value)) {
    refuse(name + " sub 0 allows at most " + std::to_string(sub0->high_limit->value) +
           " entries (HighLimit), the boot maps " + std::to_string(s.value) + " into " + pdo);
  }
}

std::vector<std::string> Checker::run() {
  for (std::uint16_t index : kRequiredObjects) {
    need(index, 0, "a CSP drive of this master needs it");
  }
  const Result<std::vector<BootStep>> steps = NodeBoot::plan(setup_);
  if (!steps) {
    refuse(steps.error().message);
    return refusals_;
  }
  for (const BootStep& s : steps.value()) {
    if (s.kind == BootStepKind::kNmt) continue;
    const bool mapping =
        s.kind == BootStepKind::kWrite && (is_rpdo_mapping(s.index) || is_tpdo_mapping(s.index));
    if (mapping && s.subindex == 0) mapping_count(s);
    if (mapping && s.subindex != 0 && s.value != 0) mapping_entry(s);
    step(s, !(mapping && s.subindex == 0));
  }
  return refusals_;
}

}  // namespace

std::vector<std::string> check_boot_against_eds(const eds::Eds& eds, const DriveSetup& setup) {
  return Checker(eds, setup).run();
}

std::uint8_t eds_object_size(const eds::Eds& eds, std::uint16_t index, std::uint8_t subindex) {
  const eds::Object* o = eds.find(index, subindex);
  return o ? eds::data_type_size(o->data_type) : 0;
}

}  // namespace gantry::canopen
