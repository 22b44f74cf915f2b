#include "gantry/canopen/eds.hpp"

#include <ini.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <tuple>
#include <utility>

namespace gantry::canopen::eds {

const char* to_string(Access a) {
  switch (a) {
    case Access::kRo:
      return "ro";
    case Access::kWo:
      return "wo";
    case Access::kRw:
      return "rw";
    case Access::kRwr:
      return "rwr";
    case Access::kRww:
      return "rww";
    case Access::kConst:
      return "const";
  }
  return "?";
}

bool readable(Access a) { return a != Access::kWo; }
bool writable(Access a) {
  return a == Access::kRw || a == Access::kWo || a == Access::kRww || a == Access::kRwr;
}

const char* to_string(ObjectList list) {
  switch (list) {
    case ObjectList::kMandatory:
      return "MandatoryObjects";
    case ObjectList::kOptional:
      return "OptionalObjects";
    case ObjectList::kManufacturer:
      return "ManufacturerObjects";
  }
  return "?";
}

namespace {

struct TypeInfo {
  std::uint16_t code;
  const char* name;
  std::uint8_t size;  // bytes; 0 = variable
  bool is_signed;
  bool is_integer;
};

// CiA 301, table 44 (the static data types).
constexpr TypeInfo kTypes[] = {
    {0x0001, "BOOLEAN", 1, false, true},          {0x0002, "INTEGER8", 1, true, true},
    {0x0003, "INTEGER16", 2, true, true},         {0x0004, "INTEGER32", 4, true, true},
    {0x0005, "UNSIGNED8", 1, false, true},        {0x0006, "UNSIGNED16", 2, false, true},
    {0x0007, "UNSIGNED32", 4, false, true},       {0x0008, "REAL32", 4, false, false},
    {0x0009, "VISIBLE_STRING", 0, false, false},  {0x000A, "OCTET_STRING", 0, false, false},
    {0x000B, "UNICODE_STRING", 0, false, false},  {0x000C, "TIME_OF_DAY", 6, false, false},
    {0x000D, "TIME_DIFFERENCE", 6, false, false}, {0x000F, "DOMAIN", 0, false, false},
    {0x0010, "INTEGER24", 3, true, true},         {0x0011, "REAL64", 8, false, false},
    {0x0012, "INTEGER40", 5, true, true},         {0x0013, "INTEGER48", 6, true, true},
    {0x0014, "INTEGER56", 7, true, true},         {0x0015, "INTEGER64", 8, true, true},
    {0x0016, "UNSIGNED24", 3, false, true},       {0x0018, "UNSIGNED40", 5, false, true},
    {0x0019, "UNSIGNED48", 6, false, true},       {0x001A, "UNSIGNED56", 7, false, true},
    {0x001B, "UNSIGNED64", 8, false, true},
};

const TypeInfo* type_info(std::uint16_t code) {
  for (const TypeInfo& t : kTypes) {
    if (t.code == code) return &t;
  }
  return nullptr;
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

// An unsigned literal of CiA 306: 0x.. hex, 0.. octal, else decimal. nullopt on any other text
// or past 2^64 - 1.
std::optional<std::uint64_t> parse_unsigned(std::string_view s) {
  if (s.empty()) return std::nullopt;
  unsigned base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    base = 16;
    s.remove_prefix(2);
  } else if (s.size() > 1 && s[0] == '0') {
    base = 8;
    s.remove_prefix(1);
  }
  std::uint64_t v = 0;
  for (char c : s) {
    unsigned d;
    if (c >= '0' && c <= '9') {
      d = static_cast<unsigned>(c - '0');
    } else if (base == 16 && std::isxdigit(static_cast<unsigned char>(c))) {
      d = static_cast<unsigned>(std::toupper(static_cast<unsigned char>(c)) - 'A' + 10);
    } else {
      return std::nullopt;
    }
    if (d >= base) return std::nullopt;
    if (v > (std::numeric_limits<std::uint64_t>::max() - d) / base) return std::nullopt;
    v = v * base + d;
  }
  return v;
}

// A literal with an optional sign; what fits int64, or an unsigned up to 2^64 - 1 stored by its
// bits (UNSIGNED64 limits), flagged by `wide`.
std::optional<std::int64_t> parse_literal(std::string_view s, bool* wide = nullptr) {
  s = trim(s);
  bool negative = false;
  if (!s.empty() && (s[0] == '-' || s[0] == '+')) {
    negative = s[0] == '-';
    s.remove_prefix(1);
  }
  const auto u = parse_unsigned(s);
  if (!u) return std::nullopt;
  if (negative) {
    if (*u > std::uint64_t{1} << 63) return std::nullopt;
    return static_cast<std::int64_t>(0 - *u);
  }
  if (*u > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    if (!wide) return std::nullopt;
    *wide = true;
  }
  return static_cast<std::int64_t>(*u);
}

// "$NODEID+0x180", "0x180+$NODEID", "$NODEID" or a literal.
std::optional<Number> parse_number(std::string_view text) {
  std::string_view s = trim(text);
  const std::string u = upper(s);
  constexpr std::string_view kNode = "$NODEID";
  Number n;
  if (const auto at = u.find(kNode); at != std::string::npos) {
    n.plus_node_id = true;
    std::string_view rest;
    if (at == 0) {
      rest = trim(s.substr(kNode.size()));
      if (rest.empty()) return n;
      if (rest[0] != '+') return std::nullopt;
      rest.remove_prefix(1);
    } else {
      rest = trim(s.substr(0, at));
      if (at + kNode.size() != s.size() || rest.empty() || rest.back() != '+') return std::nullopt;
      rest.remove_suffix(1);
    }
    const auto v = parse_literal(rest);
    if (!v) return std::nullopt;
    n.value = *v;
    return n;
  }
  bool wide = false;
  const auto v = parse_literal(s, &wide);
  if (!v) return std::nullopt;
  n.value = *v;
  return n;
}

// The range of an integer type of at most 8 bytes, as int64 (UNSIGNED64 by its bits: checked
// only for the sign).
bool in_range(const TypeInfo& t, std::int64_t v) {
  if (t.code == 0x0001) return v == 0 || v == 1;
  if (t.size >= 8) return true;
  const int bits = 8 * t.size;
  if (t.is_signed) {
    const std::int64_t hi = (std::int64_t{1} << (bits - 1)) - 1;
    return v >= -hi - 1 && v <= hi;
  }
  return v >= 0 && v <= (std::int64_t{1} << bits) - 1;
}

// ---------------------------------------------------------------------------------------------
// The lines, as libinih sees them.

struct Pair {
  std::string key;
  std::string value;
  int line;
};

struct Section {
  std::string name;  // as written
  int line = 0;
  std::vector<Pair> pairs;
};

struct Feed {
  std::string_view text;
  std::size_t pos = 0;
  int line = 0;
  std::optional<EdsError> error;            // a line inih could not be given
  std::set<int> indented;                   // lines inih would read as a continuation
  std::map<std::string, Section> sections;  // by upper-case name
  std::string source;
};

char* read_line(char* str, int num, void* stream) {
  Feed& f = *static_cast<Feed*>(stream);
  if (f.error || f.pos >= f.text.size()) return nullptr;
  const std::size_t end = f.text.find('\n', f.pos);
  const std::size_t stop = end == std::string_view::npos ? f.text.size() : end + 1;
  const std::string_view line = f.text.substr(f.pos, stop - f.pos);
  ++f.line;
  if (line.size() + 1 > static_cast<std::size_t>(num)) {
    f.error = EdsError{f.source, f.line, "", "",
                       "line of " + std::to_string(line.size()) + " characters, longer than the " +
                           std::to_string(num - 2) + " the INI reader holds"};
    return nullptr;
  }
  if (line.find('\0') != std::string_view::npos) {
    f.error = EdsError{f.source, f.line, "", "", "the line holds a NUL byte"};
    return nullptr;
  }
  std::copy(line.begin(), line.end(), str);
  str[line.size()] = '\0';
  f.pos = stop;
  const std::string_view body = trim(line);
  if (!line.empty() && (line[0] == ' ' || line[0] == '\t') && !body.empty() && body[0] != ';' &&
      body[0] != '#' && body[0] != '[') {
    f.indented.insert(f.line);
  }
  if (!body.empty() && body[0] == '[') {
    const std::size_t close = body.find(']');
    if (close != std::string_view::npos) {
      const std::string name(trim(body.substr(1, close - 1)));
      auto [it, added] = f.sections.try_emplace(upper(name));
      if (!added && !f.error) {
        f.error =
            EdsError{f.source, f.line, name, "",
                     "section given twice (first on line " + std::to_string(it->second.line) + ")"};
        return nullptr;
      }
      it->second.name = name;
      it->second.line = f.line;
    }
  }
  return str;
}

int on_pair(void* user, const char* section, const char* key, const char* value) {
  Feed& f = *static_cast<Feed*>(user);
  Section& s = f.sections[upper(section)];
  if (s.name.empty()) s.name = section;
  s.pairs.push_back({key, value, f.line});
  return 1;
}

// ---------------------------------------------------------------------------------------------
// From sections to objects.

class Builder {
 public:
  explicit Builder(Feed& feed) : f_(feed) {}

  std::optional<EdsError> run(Eds& out);

 private:
  EdsError err(const Section& s, int line, std::string key, std::string reason) const {
    return EdsError{f_.source, line, s.name, std::move(key), std::move(reason)};
  }
  // Keys of a section by upper-case name; a duplicate is an error.
  std::optional<EdsError> keys(const Section& s, std::map<std::string, const Pair*>& out) const;
  std::optional<EdsError> object(const Section& s, std::uint16_t index, std::optional<int> sub,
                                 Object& o) const;
  std::optional<EdsError> list(ObjectList which, const Eds& eds,
                               std::map<std::uint16_t, ObjectList>& listed) const;

  Feed& f_;
};

std::optional<EdsError> Builder::keys(const Section& s,
                                      std::map<std::string, const Pair*>& out) const {
  for (const Pair& p : s.pairs) {
    auto [it, added] = out.emplace(upper(p.key), &p);
    if (added) continue;
    if (f_.indented.count(p.line)) {
      return err(s, p.line, p.key,
                 "an indented line would continue the value of the line before; CiA 306 has no "
                 "continuation lines");
    }
    return err(s, p.line, p.key,
               "key given twice (first on line " + std::to_string(it->second->line) + ")");
  }
  return std::nullopt;
}

// "1018" -> 0x1018; "1018sub1" -> (0x1018, 1). nullopt for sections that are not objects.
bool object_section(const std::string& upper_name, std::uint16_t& index, std::optional<int>& sub) {
  auto hex = [](std::string_view s, std::size_t max_digits) -> std::optional<std::uint32_t> {
    if (s.empty() || s.size() > max_digits) return std::nullopt;
    std::uint32_t v = 0;
    for (char c : s) {
      if (!std::isxdigit(static_cast<unsigned char>(c))) return std::nullopt;
      v = v * 16 + static_cast<std::uint32_t>(
                       std::isdigit(static_cast<unsigned char>(c)) ? c - '0' : c - 'A' + 10);
    }
    return v;
  };
  if (upper_name.size() < 4) return false;
  const auto i = hex(std::string_view(upper_name).substr(0, 4), 4);
  if (!i) return false;
  index = static_cast<std::uint16_t>(*i);
  const std::string_view rest = std::string_view(upper_name).substr(4);
  if (rest.empty()) {
    sub.reset();
    return true;
  }
  if (rest.substr(0, 3) != "SUB") return false;
  const auto s = hex(rest.substr(3), 2);
  if (!s) return false;
  sub = static_cast<int>(*s);
  return true;
}

std::optional<EdsError> Builder::object(const Section& s, std::uint16_t index,
                                        std::optional<int> sub, Object& o) const {
  std::map<std::string, const Pair*> k;
  if (auto e = keys(s, k)) return e;
  o.index = index;
  o.subindex = static_cast<std::uint8_t>(sub.value_or(0));
  o.is_sub = sub.has_value();
  o.line = s.line;
  auto get = [&](const char* key) -> const Pair* {
    const auto it = k.find(key);
    return it == k.end() ? nullptr : it->second;
  };
  auto unsigned_key = [&](const char* key, const char* name, std::uint64_t max,
                          std::uint64_t& out) -> std::optional<EdsError> {
    const Pair* p = get(key);
    const auto v = parse_unsigned(trim(p->value));
    if (!v || *v > max) {
      return err(s, p->line, name,
                 "\"" + p->value + "\" is not a number from 0 to " + std::to_string(max));
    }
    out = *v;
    return std::nullopt;
  };
  const Pair* name = get("PARAMETERNAME");
  if (!name || trim(name->value).empty()) return err(s, s.line, "ParameterName", "missing");
  o.parameter_name = std::string(trim(name->value));
  if (get("OBJECTTYPE")) {
    std::uint64_t t = 0;
    if (auto e = unsigned_key("OBJECTTYPE", "ObjectType", 0xFF, t)) return e;
    if (t != 0x2 && t != 0x7 && t != 0x8 && t != 0x9) {
      return err(s, get("OBJECTTYPE")->line, "ObjectType",
                 "must be 0x2 (DOMAIN), 0x7 (VAR), 0x8 (ARRAY) or 0x9 (RECORD), got " +
                     get("OBJECTTYPE")->value);
    }
    o.object_type = static_cast<ObjectType>(t);
  }
  if (const Pair* c = get("COMPACTSUBOBJ"); c && trim(c->value) != "0" && !trim(c->value).empty()) {
    return err(s, c->line, "CompactSubObj",
               "compact sub-objects are not supported: list every sub-object in its own "
               "[XXXXsubY] section");
  }
  if (o.is_sub && !o.is_variable() && o.object_type != ObjectType::kDomain) {
    return err(s, get("OBJECTTYPE")->line, "ObjectType", "a sub-object must be a VAR or DOMAIN");
  }
  if (o.object_type == ObjectType::kArray || o.object_type == ObjectType::kRecord) {
    if (!get("SUBNUMBER")) return err(s, s.line, "SubNumber", "missing (an ARRAY or RECORD)");
    std::uint64_t n = 0;
    if (auto e = unsigned_key("SUBNUMBER", "SubNumber", 0xFF, n)) return e;
    if (n == 0) return err(s, get("SUBNUMBER")->line, "SubNumber", "must be at least 1 (sub 0)");
    o.sub_number = static_cast<std::uint8_t>(n);
    return std::nullopt;
  }
  // A VAR or DOMAIN: its type, access and values.
  if (!get("DATATYPE")) return err(s, s.line, "DataType", "missing");
  std::uint64_t dt = 0;
  if (auto e = unsigned_key("DATATYPE", "DataType", 0xFFFF, dt)) return e;
  o.data_type = static_cast<std::uint16_t>(dt);
  const TypeInfo* type = type_info(o.data_type);
  if (!type) {
    return err(
        s, get("DATATYPE")->line, "DataType", "0x" + [&] {
          char b[8];
          std::snprintf(b, sizeof b, "%04X", o.data_type);
          return std::string(b);
        }() + " is not a CiA 301 basic data type");
  }
  const Pair* acc = get("ACCESSTYPE");
  if (!acc) return err(s, s.line, "AccessType", "missing");
  const std::string a = upper(trim(acc->value));
  if (a == "RO") {
    o.access = Access::kRo;
  } else if (a == "WO") {
    o.access = Access::kWo;
  } else if (a == "RW") {
    o.access = Access::kRw;
  } else if (a == "RWR") {
    o.access = Access::kRwr;
  } else if (a == "RWW") {
    o.access = Access::kRww;
  } else if (a == "CONST") {
    o.access = Access::kConst;
  } else {
    return err(s, acc->line, "AccessType",
               "\"" + acc->value + "\" is none of ro, wo, rw, rwr, rww, const");
  }
  if (get("PDOMAPPING")) {
    std::uint64_t m = 0;
    if (auto e = unsigned_key("PDOMAPPING", "PDOMapping", 1, m)) return e;
    o.pdo_mapping = m == 1;
  }
  struct Limit {
    const char* key;
    const char* name;
    std::optional<Number>* out;
  };
  for (const Limit& l : {Limit{"DEFAULTVALUE", "DefaultValue", &o.default_value},
                         Limit{"LOWLIMIT", "LowLimit", &o.low_limit},
                         Limit{"HIGHLIMIT", "HighLimit", &o.high_limit}}) {
    const Pair* p = get(l.key);
    if (!p) continue;
    if (l.out == &o.default_value) o.default_text = p->value;
    if (!type->is_integer || trim(p->value).empty()) continue;
    const auto n = parse_number(p->value);
    if (!n) {
      return err(s, p->line, l.name,
                 "\"" + p->value + "\" is not a number (decimal, 0x hex, 0 octal, $NODEID+n)");
    }
    if (!n->plus_node_id && !in_range(*type, n->value)) {
      return err(s, p->line, l.name, p->value + " is outside the range of " + type->name);
    }
    *l.out = *n;
  }
  if (o.low_limit && o.high_limit && !o.low_limit->plus_node_id && !o.high_limit->plus_node_id &&
      o.low_limit->value > o.high_limit->value && type->size < 8) {
    return err(s, get("HIGHLIMIT")->line, "HighLimit", "is below LowLimit");
  }
  return std::nullopt;
}

std::string hex4(std::uint16_t v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%04X", v);
  return b;
}

std::optional<EdsError> Builder::list(ObjectList which, const Eds& eds,
                                      std::map<std::uint16_t, ObjectList>& listed) const {
  const std::string name = to_string(which);
  const auto it = f_.sections.find(upper(name));
  if (it == f_.sections.end()) {
    if (which == ObjectList::kMandatory) {
      return EdsError{f_.source, 0, name, "", "missing section (CiA 306 requires it)"};
    }
    return std::nullopt;
  }
  const Section& s = it->second;
  std::map<std::string, const Pair*> k;
  if (auto e = keys(s, k)) return e;
  const auto count_it = k.find("SUPPORTEDOBJECTS");
  if (count_it == k.end()) return err(s, s.line, "SupportedObjects", "missing");
  const auto count = parse_unsigned(trim(count_it->second->value));
  if (!count || *count > 0xFFFF) {
    return err(s, count_it->second->line, "SupportedObjects",
               "\"" + count_it->second->value + "\" is not a number from 0 to 65535");
  }
  if (k.size() - 1 != *count) {
    return err(
        s, count_it->second->line, "SupportedObjects",
        "says " + std::to_string(*count) + ", the section lists " + std::to_string(k.size() - 1));
  }
  for (const auto& [key, pair] : k) {
    if (key == "SUPPORTEDOBJECTS") continue;
    const auto n = parse_unsigned(key);
    if (!n || *n < 1 || *n > *count || (key.size() > 1 && key[0] == '0')) {
      return err(s, pair->line, pair->key,
                 "must be a number from 1 to SupportedObjects (" + std::to_string(*count) + ")");
    }
    const auto index = parse_unsigned(trim(pair->value));
    if (!index || *index > 0xFFFF) {
      return err(s, pair->line, pair->key, "\"" + pair->value + "\" is not an object index");
    }
    const auto i = static_cast<std::uint16_t>(*index);
    const bool manufacturer = i >= 0x2000 && i <= 0x5FFF;
    if (manufacturer != (which == ObjectList::kManufacturer)) {
      return err(s, pair->line, pair->key,
                 hex4(i) + (manufacturer ? " is a manufacturer object (0x2000..0x5FFF): list it in "
                                           "[ManufacturerObjects]"
                                         : " is not in the manufacturer range 0x2000..0x5FFF"));
    }
    if (!eds.find_object(i)) {
      return err(s, pair->line, pair->key,
                 hex4(i) + " is listed, but has no section [" + hex4(i).substr(2) + "]");
    }
    if (const auto [at, added] = listed.emplace(i, which); !added) {
      return err(s, pair->line, pair->key,
                 hex4(i) + " is listed twice (also in [" + to_string(at->second) + "])");
    }
  }
  if (which == ObjectList::kMandatory) {
    for (std::uint16_t m : {0x1000, 0x1001, 0x1018}) {
      if (!listed.count(m)) {
        return err(s, s.line, "", hex4(m) + " is missing (CiA 306 makes it mandatory)");
      }
    }
  }
  return std::nullopt;
}

std::optional<EdsError> Builder::run(Eds& out) {
  std::vector<std::pair<Object, const Section*>> found;
  for (const auto& [upper_name, s] : f_.sections) {
    std::uint16_t index = 0;
    std::optional<int> sub;
    if (!object_section(upper_name, index, sub)) continue;
    Object o;
    if (auto e = object(s, index, sub, o)) return e;
    found.emplace_back(std::move(o), &s);
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return std::tuple(a.first.index, a.first.is_sub, a.first.subindex) <
           std::tuple(b.first.index, b.first.is_sub, b.first.subindex);
  });
  for (const auto& [o, s] : found) out.objects.push_back(o);
  for (std::size_t i = 0; i < found.size(); ++i) {
    const Object& o = out.objects[i];
    const Section& s = *found[i].second;
    const Object* parent = out.find_object(o.index);
    if (o.is_sub) {
      if (!parent) {
        return err(
            s, o.line, "",
            "sub-object without its object: there is no section [" + hex4(o.index).substr(2) + "]");
      }
      if (parent->is_variable() || parent->object_type == ObjectType::kDomain) {
        return err(s, o.line, "",
                   "sub-object of " + hex4(o.index) + ", which is a VAR (ObjectType 0x7)");
      }
      continue;
    }
    if (!o.sub_number) continue;
    const int subs = out.sub_count(o.index);
    if (subs != *o.sub_number) {
      return err(s, o.line, "SubNumber",
                 "says " + std::to_string(*o.sub_number) + ", the file has " +
                     std::to_string(subs) + " sub-objects [" + hex4(o.index).substr(2) + "subN]");
    }
    if (!out.find(o.index, 0)) {
      return err(s, o.line, "", "an ARRAY or RECORD needs sub-object 0 (its highest sub-index)");
    }
  }
  std::map<std::uint16_t, ObjectList> listed;
  for (ObjectList l : {ObjectList::kMandatory, ObjectList::kOptional, ObjectList::kManufacturer}) {
    if (auto e = list(l, out, listed)) return e;
  }
  for (const Object& o : out.objects) {
    if (o.is_sub || listed.count(o.index)) continue;
    return EdsError{f_.source, o.line, hex4(o.index).substr(2), "",
                    "the object is in none of [MandatoryObjects], [OptionalObjects], "
                    "[ManufacturerObjects]"};
  }
  return std::nullopt;
}

}  // namespace

std::uint8_t data_type_size(std::uint16_t data_type) {
  const TypeInfo* t = type_info(data_type);
  return t ? t->size : 0;
}

std::string data_type_name(std::uint16_t data_type) {
  if (const TypeInfo* t = type_info(data_type)) return t->name;
  return hex4(data_type);
}

bool data_type_signed(std::uint16_t data_type) {
  const TypeInfo* t = type_info(data_type);
  return t && t->is_signed;
}

bool data_type_known(std::uint16_t data_type) { return type_info(data_type) != nullptr; }

bool data_type_holds(std::uint16_t data_type, std::int64_t value) {
  const TypeInfo* t = type_info(data_type);
  return t && t->is_integer && t->size <= 4 && in_range(*t, value);
}

const Object* Eds::find_object(std::uint16_t index) const {
  const auto it = std::lower_bound(objects.begin(), objects.end(), index,
                                   [](const Object& o, std::uint16_t i) { return o.index < i; });
  return it != objects.end() && it->index == index && !it->is_sub ? &*it : nullptr;
}

const Object* Eds::find(std::uint16_t index, std::uint8_t subindex) const {
  const Object* o = find_object(index);
  if (!o) return nullptr;
  if (o->is_variable() || o->object_type == ObjectType::kDomain) {
    return subindex == 0 ? o : nullptr;
  }
  for (const Object* s = o + 1; s != objects.data() + objects.size() && s->index == index; ++s) {
    if (s->subindex == subindex) return s;
  }
  return nullptr;
}

int Eds::sub_count(std::uint16_t index) const {
  int n = 0;
  for (const Object& o : objects) n += o.index == index && o.is_sub;
  return n;
}

std::string EdsError::message() const {
  std::string m = file;
  if (line > 0) m += ":" + std::to_string(line);
  m += ": ";
  if (!section.empty()) m += "[" + section + "] ";
  if (!key.empty()) m += key + ": ";
  return m + reason;
}

ParseResult parse(std::string_view text, const std::string& source) {
  ParseResult r;
  r.eds.source = source;
  Feed f;
  f.text = text;
  f.source = source;
  const int bad_line = ini_parse_stream(read_line, &f, on_pair, &f);
  if (f.error) {
    r.error = std::move(f.error);
    return r;
  }
  if (bad_line > 0) {
    r.error = EdsError{source, bad_line, "", "", "not a [section], a key=value line or a comment"};
    return r;
  }
  if (bad_line < 0) {
    r.error = EdsError{source, 0, "", "", "the INI reader ran out of memory"};
    return r;
  }
  Builder b(f);
  if (auto e = b.run(r.eds)) {
    r.error = std::move(e);
    r.eds.objects.clear();
  }
  return r;
}

}  // namespace gantry::canopen::eds
