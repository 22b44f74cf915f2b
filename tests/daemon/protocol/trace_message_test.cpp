// The job trace's wire format (protocol/trace_message.hpp): what is encoded decodes to the very
// same values (doubles bit for bit), and a payload that is not what it says is refused by name.

#include "gantry/protocol/trace_message.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace gantry::daemon::protocol {
namespace {

TraceRow row(std::uint32_t i) {
  TraceRow r;
  r.job_id = 7;
  r.index = i;
  r.flags = static_cast<std::uint8_t>(i % 16);
  r.from_ring = i % 2;
  r.enabled = i % 3 == 0;
  r.sent = i % 5 != 0;
  r.moving = i % 7 != 0;
  r.sync = 1'000'000'000'000ull + i;
  r.time_us = 4'000'000'000'000ll + 997 * static_cast<std::int64_t>(i);  // beyond 32 bits
  for (int a = 0; a < 3; ++a) {
    r.p[a] = 0.1 * i + a + 1e-17;
    r.v[a] = -std::nextafter(123.456, 0.0) * (a + 1);
    r.a[a] = std::numeric_limits<double>::denorm_min() * i;
    r.j[a] = -2400.0 / (i + 1);
    r.target[a] = -2'000'000'000 + static_cast<std::int32_t>(i) * (a + 1);
    r.actual[a] = 2'000'000'000 - static_cast<std::int32_t>(i);
    r.actual_valid[a] = (i + a) % 2 == 0;
  }
  return r;
}

TEST(TraceMessage, AHeaderDecodesToWhatWasEncoded) {
  TraceHeader h;
  h.period_us = 500;
  h.job_id = 255;
  h.rows = 12345;
  h.capacity = 30000;
  h.dropped = 17;
  h.lost = 3;
  h.complete = true;
  h.axes = {{"x", 1000.0, 1, 0}, {"y", 4096.0 / 5.0, -1, -123456}, {"z", 0.5, 1, 2'000'000'000}};
  const auto bytes = encode_trace_header(h);
  const auto back = decode_trace_header(bytes);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back.value(), h);
  EXPECT_DOUBLE_EQ(back.value().axes[1].to_mm(-123456 - 8192), 10.0);
}

TEST(TraceMessage, RowsDecodeBitForBitInChunks) {
  std::vector<TraceRow> rows;
  for (std::uint32_t i = 0; i < 300; ++i) rows.push_back(row(i));
  std::vector<TraceRow> got;
  for (std::uint32_t first = 0; first < rows.size(); first += 128) {
    const std::size_t n = std::min<std::size_t>(128, rows.size() - first);
    const auto bytes = encode_trace_rows(first, std::span(rows).subspan(first, n), 3);
    EXPECT_EQ(bytes.size(), 8 + n * trace_row_bytes(3));
    const Status st = decode_trace_rows(bytes, 3, &got);
    ASSERT_TRUE(st) << st.message();
  }
  ASSERT_EQ(got.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(got[i], rows[i]) << "row " << i;
  EXPECT_EQ(decode_trace_end(encode_trace_end(300)), 300u);
}

TEST(TraceMessage, TwoAxesCarryTwoAxes) {
  TraceRow r = row(4);
  r.p[2] = r.v[2] = r.a[2] = r.j[2] = 0.0;
  r.target[2] = r.actual[2] = 0;
  r.actual_valid[2] = false;
  std::vector<TraceRow> got;
  const auto bytes = encode_trace_rows(0, std::span(&r, 1), 2);
  EXPECT_EQ(bytes.size(), 8 + trace_row_bytes(2));
  const Status st = decode_trace_rows(bytes, 2, &got);
  ASSERT_TRUE(st) << st.message();
  EXPECT_EQ(got.at(0), r);
}

TEST(TraceMessage, WhatIsNotATraceIsRefusedByName) {
  // The refusal of a header, or "" when it decodes.
  auto header_error = [](std::span<const std::uint8_t> bytes) {
    const auto h = decode_trace_header(bytes);
    if (h) return std::string();
    EXPECT_EQ(h.error().code, ErrorCode::kBadInput);
    return h.error().message;
  };
  EXPECT_EQ(header_error(std::vector<std::uint8_t>(5, 0)), "trace header of 5 bytes, too short");
  TraceHeader h;
  h.axes = {{"x", 1000.0, 1, 0}};
  auto bytes = encode_trace_header(h);
  bytes[0] = 9;
  EXPECT_EQ(header_error(bytes), "trace format 9, expected 2");
  bytes = encode_trace_header(h);
  bytes[1] = 7;
  EXPECT_EQ(header_error(bytes), "trace of 7 axes (1..6)");
  bytes = encode_trace_header(h);
  bytes.pop_back();
  EXPECT_EQ(header_error(bytes), "trace header cut short in axis 0's name");

  std::vector<TraceRow> got;
  const TraceRow r = row(1);
  auto chunk = encode_trace_rows(1, std::span(&r, 1), 3);
  Status st = decode_trace_rows(chunk, 3, &got);
  EXPECT_FALSE(st);
  EXPECT_EQ(st.code(), ErrorCode::kBadInput);
  EXPECT_EQ(st.message(), "trace rows: chunk starts at row 1, expected 0");
  chunk = encode_trace_rows(0, std::span(&r, 1), 3);
  chunk.pop_back();
  st = decode_trace_rows(chunk, 3, &got);
  EXPECT_FALSE(st);
  EXPECT_EQ(st.message(), "trace rows: 147 bytes for 1 rows of 148");
  EXPECT_TRUE(got.empty());
  EXPECT_FALSE(decode_trace_end(std::vector<std::uint8_t>(3, 0)));
}

}  // namespace
}  // namespace gantry::daemon::protocol
