// The numeric CSV reader (via points, durations) on arbitrary bytes.
#include <cstdint>
#include <string_view>

#include "gantry/csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto t = gantry::parse_numeric_csv(text, "fuzz.csv");
  if (t) {
    for (const auto& row : t.value().rows) {
      if (row.size() != t.value().rows.front().size()) __builtin_trap();  // ragged must be refused
    }
  }
  (void)gantry::parse_number_list(text, "fuzz");
  return 0;
}
