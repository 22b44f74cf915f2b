#pragma once
// The part of reading a TOML file that the job file and the configuration share: errors that
// name the file, the line and the key, and refusing unknown keys (a typo must never pass).

#include <toml++/toml.h>

#include <set>
#include <string>
#include <utility>

#include "gantry/result.hpp"

namespace gantry {

class TomlReader {
 public:
  explicit TomlReader(std::string source) : source_(std::move(source)) {}

  // "FILE:LINE: KEY: WHAT" (the line when the node has one).
  Error error_at(const toml::node* node, const std::string& key, const std::string& what) const {
    std::string where = source_;
    if (node && node->source().begin.line) {
      where += ":" + std::to_string(node->source().begin.line);
    }
    return Error{ErrorCode::kBadInput, where + ": " + key + ": " + what};
  }

  // Refuses the first key of `t` that is not in `allowed`, listing what is allowed.
  Status check_keys(const toml::table& t, const std::string& prefix,
                    const std::set<std::string>& allowed) const {
    for (const auto& [k, v] : t) {
      const std::string key(k.str());
      if (!allowed.count(key)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        return error_at(&v, prefix + key, "unknown key (expected one of: " + list + ")");
      }
    }
    return {};
  }

  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

}  // namespace gantry
