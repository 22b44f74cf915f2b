#include "gantry/sim/object_dictionary.hpp"

#include <algorithm>
#include <cassert>

namespace gantry::sim {

std::size_t size_of(DataType type) {
  switch (type) {
    case DataType::kU8:
    case DataType::kI8:
      return 1;
    case DataType::kU16:
    case DataType::kI16:
      return 2;
    case DataType::kU32:
    case DataType::kI32:
      return 4;
    case DataType::kString:
      return 0;
  }
  return 0;
}

namespace {
std::uint32_t key(std::uint16_t index, std::uint8_t sub) {
  return (static_cast<std::uint32_t>(index) << 8) | sub;
}
bool before(const Entry& e, std::uint32_t k) { return key(e.index, e.sub) < k; }
}  // namespace

void ObjectDictionary::add(Entry entry) {
  entry.default_value = entry.value;
  const std::uint32_t k = key(entry.index, entry.sub);
  auto it = std::lower_bound(entries_.begin(), entries_.end(), k, before);
  if (it != entries_.end() && key(it->index, it->sub) == k) {
    *it = std::move(entry);
  } else {
    entries_.insert(it, std::move(entry));
  }
}

void ObjectDictionary::add(std::uint16_t index, std::uint8_t sub, DataType type, Access access,
                           std::int64_t value, std::int64_t min, std::int64_t max, std::uint8_t pdo,
                           const char* name) {
  Entry e;
  e.index = index;
  e.sub = sub;
  e.type = type;
  e.access = access;
  e.pdo = pdo;
  e.min = min;
  e.max = max;
  e.value = value;
  e.name = name;
  add(std::move(e));
}

void ObjectDictionary::add_string(std::uint16_t index, std::uint8_t sub, std::string text,
                                  const char* name) {
  Entry e;
  e.index = index;
  e.sub = sub;
  e.type = DataType::kString;
  e.access = Access::kConst;
  e.text = std::move(text);
  e.name = name;
  add(std::move(e));
}

Entry* ObjectDictionary::find(std::uint16_t index, std::uint8_t sub) {
  const std::uint32_t k = key(index, sub);
  auto it = std::lower_bound(entries_.begin(), entries_.end(), k, before);
  return it != entries_.end() && key(it->index, it->sub) == k ? &*it : nullptr;
}

const Entry* ObjectDictionary::find(std::uint16_t index, std::uint8_t sub) const {
  return const_cast<ObjectDictionary*>(this)->find(index, sub);
}

bool ObjectDictionary::has_index(std::uint16_t index) const {
  auto it = std::lower_bound(entries_.begin(), entries_.end(), key(index, 0), before);
  return it != entries_.end() && it->index == index;
}

std::int64_t ObjectDictionary::get(std::uint16_t index, std::uint8_t sub) const {
  const Entry* e = find(index, sub);
  assert(e != nullptr);
  return e ? e->value : 0;
}

void ObjectDictionary::set(std::uint16_t index, std::uint8_t sub, std::int64_t value) {
  Entry* e = find(index, sub);
  assert(e != nullptr);
  if (e) e->value = value;
}

void ObjectDictionary::restore_defaults(std::uint16_t first, std::uint16_t last) {
  for (Entry& e : entries_) {
    if (e.index >= first && e.index <= last) e.value = e.default_value;
  }
}

std::string ObjectDictionary::object_name(std::uint16_t index) const {
  const auto it = object_names_.find(index);
  return it == object_names_.end() ? std::string() : it->second;
}

std::uint32_t ObjectDictionary::check_read(std::uint16_t index, std::uint8_t sub) const {
  if (!has_index(index)) return sdo_abort::kObjectDoesNotExist;
  if (find(index, sub) == nullptr) return sdo_abort::kSubindexDoesNotExist;
  return 0;
}

std::uint32_t ObjectDictionary::check_write(std::uint16_t index, std::uint8_t sub, std::size_t size,
                                            std::int64_t value) const {
  if (!has_index(index)) return sdo_abort::kObjectDoesNotExist;
  const Entry* e = find(index, sub);
  if (e == nullptr) return sdo_abort::kSubindexDoesNotExist;
  if (!e->writable()) return sdo_abort::kReadOnly;
  if (size != 0 && size != e->size()) return sdo_abort::kLengthMismatch;
  if (value < e->min || value > e->max) return sdo_abort::kValueRange;
  return 0;
}

std::uint32_t ObjectDictionary::encode(DataType type, std::int64_t value) {
  const std::size_t n = size_of(type);
  const std::uint64_t raw = static_cast<std::uint64_t>(value);
  return n >= 4 ? static_cast<std::uint32_t>(raw)
                : static_cast<std::uint32_t>(raw & ((std::uint64_t{1} << (8 * n)) - 1));
}

std::int64_t ObjectDictionary::decode(DataType type, std::uint32_t raw) {
  switch (type) {
    case DataType::kU8:
      return raw & 0xFF;
    case DataType::kI8:
      return static_cast<std::int8_t>(raw & 0xFF);
    case DataType::kU16:
      return raw & 0xFFFF;
    case DataType::kI16:
      return static_cast<std::int16_t>(raw & 0xFFFF);
    case DataType::kU32:
      return raw;
    case DataType::kI32:
      return static_cast<std::int32_t>(raw);
    case DataType::kString:
      return 0;
  }
  return 0;
}

}  // namespace gantry::sim
