// core/src/csv.cpp on its own: the numeric CSV the command line reads (via points, durations),
// the inline number lists and the round-trip number format.
#include "gantry/csv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace gantry {
namespace {

TEST(NumericCsv, HeaderCommentsBlankLinesAndLineNumbers) {
  const auto t =
      parse_numeric_csv("x, y ,z\n# a comment\n\n1,2,3   # trailing\n4,-5.5,+6\n", "P.csv");
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t.value().header, (std::vector<std::string>{"x", "y", "z"}));
  ASSERT_EQ(t.value().rows.size(), 2u);
  EXPECT_EQ(t.value().rows[0], (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(t.value().rows[1], (std::vector<double>{4, -5.5, 6}));
  EXPECT_EQ(t.value().line_numbers, (std::vector<int>{4, 5}));
}

TEST(NumericCsv, WhiteSpaceSeparatesWhenALineHasNoComma) {
  const auto t = parse_numeric_csv("1\t2  3\r\n4 5 6", "P.csv");
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_TRUE(t.value().header.empty());
  EXPECT_EQ(t.value().rows[0], (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(t.value().rows[1], (std::vector<double>{4, 5, 6}));
}

TEST(NumericCsv, ANonNumericCellAfterTheFirstLineIsRefusedWithItsPlace) {
  const auto t = parse_numeric_csv("1,2\n3,abc\n", "P.csv");
  ASSERT_FALSE(t);
  EXPECT_EQ(t.error().code, ErrorCode::kBadInput);
  EXPECT_EQ(t.error().message, "P.csv:2: column 2 'abc' is not a number");
}

TEST(NumericCsv, RowsOfAnotherWidthAreRefused) {
  const auto against_rows = parse_numeric_csv("1,2,3\n4,5\n", "P.csv");
  ASSERT_FALSE(against_rows);
  EXPECT_EQ(against_rows.error().message, "P.csv:2: expected 3 columns, found 2");
  const auto against_header = parse_numeric_csv("x,y\n1,2,3\n", "P.csv");
  ASSERT_FALSE(against_header);
  EXPECT_EQ(against_header.error().message, "P.csv:2: expected 2 columns, found 3");
}

TEST(NumericCsv, AFileWithoutDataRowsIsRefused) {
  for (const char* text : {"", "# only a comment\n", "x,y,z\n", "\n\n"}) {
    const auto t = parse_numeric_csv(text, "P.csv");
    ASSERT_FALSE(t) << "'" << text << "'";
    EXPECT_EQ(t.error().message, "P.csv: no data rows");
  }
}

TEST(NumericCsv, PartialNumbersAreNotNumbers) {
  // from_chars would read "1.5" of "1.5mm"; the whole cell must be the number.
  const auto t = parse_numeric_csv("1,2\n1.5mm,2\n", "P.csv");
  ASSERT_FALSE(t);
  EXPECT_EQ(t.error().message, "P.csv:2: column 1 '1.5mm' is not a number");
}

TEST(NumberList, ReadsCommaOrSpaceSeparatedNumbers) {
  const auto a = parse_number_list("0.5,0.4, 0.6", "--durations");
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a.value(), (std::vector<double>{0.5, 0.4, 0.6}));
  const auto b = parse_number_list(" 1 2\t3 ", "--durations");
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_EQ(b.value(), (std::vector<double>{1, 2, 3}));
}

TEST(NumberList, RefusesEmptyListsAndNonNumbersByItem) {
  const auto empty = parse_number_list("  ", "--durations");
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().message, "--durations: empty list");
  const auto bad = parse_number_list("1,x,3", "--durations");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "--durations: item 2 'x' is not a number");
}

TEST(FormatNumber, ReadsBackAsTheSameDouble) {
  for (double v : {0.1, 1.0 / 3.0, -2.5e-12, 123456789.123, 1e300,
                   std::numeric_limits<double>::denorm_min()}) {
    const std::string text = format_number(v);
    const auto back = parse_number_list(text, "v");
    ASSERT_TRUE(back) << text;
    EXPECT_EQ(back.value()[0], v) << text;
  }
  EXPECT_EQ(format_number(0.5), "0.5");
}

}  // namespace
}  // namespace gantry
