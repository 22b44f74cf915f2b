#pragma once
// Numeric CSV as the command line reads it (via points, durations): one row per line, cells
// separated by commas (or white space), `#` starts a comment, blank lines are skipped, and a
// first line that is not numeric is a header. Errors name the file, the line and the problem.

#include <string>
#include <string_view>
#include <vector>

#include "gantry/result.hpp"

namespace gantry {

struct NumericTable {
  std::vector<std::string> header;        // empty when the file has none
  std::vector<std::vector<double>> rows;  // all rows have the same number of cells
  std::vector<int> line_numbers;          // source line of each row, for later messages
};

// `source` names the file in messages ("P.csv:4: ...").
Result<NumericTable> parse_numeric_csv(std::string_view text, const std::string& source);

// A list of numbers written inline: "0.5,0.4,0.6".
Result<std::vector<double>> parse_number_list(std::string_view text, const std::string& what);

// Shortest text that reads back as exactly the same double.
std::string format_number(double value);

}  // namespace gantry
