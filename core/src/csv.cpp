#include "gantry/csv.hpp"

#include <charconv>
#include <cmath>

namespace gantry {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// Splits on commas, or on runs of white space when the line has no comma.
std::vector<std::string_view> split_cells(std::string_view line) {
  std::vector<std::string_view> cells;
  const bool commas = line.find(',') != std::string_view::npos;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= line.size(); ++i) {
    const bool end = i == line.size();
    const bool sep = !end && (commas ? line[i] == ',' : (line[i] == ' ' || line[i] == '\t'));
    if (end || sep) {
      std::string_view cell = trim(line.substr(start, i - start));
      if (commas || !cell.empty()) cells.push_back(cell);
      start = i + 1;
    }
  }
  return cells;
}

// A number in the strict sense: the whole cell, finite or not (non-finite values are refused by
// the validation that knows what the number means, with a message of its own).
bool parse_double(std::string_view cell, double& out) {
  if (cell.empty()) return false;
  if (cell.front() == '+') cell.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), out);
  return ec == std::errc() && ptr == cell.data() + cell.size();
}

}  // namespace

Result<NumericTable> parse_numeric_csv(std::string_view text, const std::string& source) {
  NumericTable table;
  int line_no = 0;
  std::size_t pos = 0;
  bool first_content = true;
  while (pos <= text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (const auto hash = line.find('#'); hash != std::string_view::npos)
      line = line.substr(0, hash);
    line = trim(line);
    if (line.empty()) {
      if (eol == text.size()) break;
      continue;
    }
    const auto cells = split_cells(line);
    std::vector<double> values(cells.size());
    int bad = -1;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (!parse_double(cells[i], values[i])) {
        bad = static_cast<int>(i);
        break;
      }
    }
    if (bad >= 0 && first_content) {
      for (auto c : cells) table.header.emplace_back(c);
      first_content = false;
      continue;
    }
    first_content = false;
    const std::string where = source + ":" + std::to_string(line_no) + ": ";
    if (bad >= 0) {
      const std::string cell(cells[bad]);
      return Error{ErrorCode::kBadInput,
                   where + "column " + std::to_string(bad + 1) + " '" + cell + "' is not a number"};
    }
    const std::size_t expected = !table.rows.empty()     ? table.rows.front().size()
                                 : !table.header.empty() ? table.header.size()
                                                         : values.size();
    if (values.size() != expected) {
      return Error{ErrorCode::kBadInput, where + "expected " + std::to_string(expected) +
                                             " columns, found " + std::to_string(values.size())};
    }
    table.rows.push_back(std::move(values));
    table.line_numbers.push_back(line_no);
    if (eol == text.size()) break;
  }
  if (table.rows.empty()) {
    return Error{ErrorCode::kBadInput, source + ": no data rows"};
  }
  return table;
}

Result<std::vector<double>> parse_number_list(std::string_view text, const std::string& what) {
  std::vector<double> out;
  const auto cells = split_cells(trim(text));
  for (std::size_t i = 0; i < cells.size(); ++i) {
    double v = 0.0;
    if (!parse_double(cells[i], v)) {
      return Error{ErrorCode::kBadInput, what + ": item " + std::to_string(i + 1) + " '" +
                                             std::string(cells[i]) + "' is not a number"};
    }
    out.push_back(v);
  }
  if (out.empty()) return Error{ErrorCode::kBadInput, what + ": empty list"};
  return out;
}

std::string format_number(double value) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, value);
  return ec == std::errc() ? std::string(buf, ptr) : std::string("nan");
}

}  // namespace gantry
