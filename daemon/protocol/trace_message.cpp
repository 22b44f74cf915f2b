#include "gantry/protocol/trace_message.hpp"

#include <bit>
#include <cstring>
#include <utility>

namespace gantry::daemon::protocol {

namespace {

// Status bits of a row.
constexpr std::uint8_t kFromRing = 1, kEnabled = 2, kSent = 4, kMoving = 8;
constexpr std::size_t kRowFixed = 4 + 4 + 1 + 1 + 1 + 1 + 8 + 8;
constexpr std::size_t kRowPerAxis = 4 * 8 + 4 + 4;
constexpr std::size_t kHeaderFixed = 1 + 1 + 2 + 6 * 4 + 1;

Error bad(std::string message) { return {ErrorCode::kBadInput, std::move(message)}; }

struct Writer {
  std::vector<std::uint8_t>& out;
  void u8(std::uint8_t v) { out.push_back(v); }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
};

struct Reader {
  std::span<const std::uint8_t> in;
  std::size_t at = 0;
  bool ok(std::size_t n) const { return at + n <= in.size(); }
  std::uint8_t u8() { return in[at++]; }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t{in[at++]} << (8 * i);
    return v;
  }
  std::uint64_t u64() {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t{in[at++]} << (8 * i);
    return v;
  }
  double f64() { return std::bit_cast<double>(u64()); }
};

}  // namespace

std::size_t trace_row_bytes(int axes) {
  return kRowFixed + kRowPerAxis * static_cast<std::size_t>(axes);
}

std::vector<std::uint8_t> encode_trace_header(const TraceHeader& h) {
  std::vector<std::uint8_t> out;
  Writer w{out};
  w.u8(kTraceFormat);
  w.u8(static_cast<std::uint8_t>(h.axes.size()));
  w.u8(0);
  w.u8(0);
  w.u32(h.period_us);
  w.u32(h.job_id);
  w.u32(h.rows);
  w.u32(h.capacity);
  w.u32(h.dropped);
  w.u32(h.lost);
  w.u8(h.complete ? 1 : 0);
  for (const TraceAxis& a : h.axes) {
    w.f64(a.counts_per_mm);
    w.u32(static_cast<std::uint32_t>(a.offset_counts));
    w.u8(a.sign < 0 ? 1 : 0);
    const std::size_t n = std::min<std::size_t>(a.name.size(), 255);
    w.u8(static_cast<std::uint8_t>(n));
    out.insert(out.end(), a.name.begin(), a.name.begin() + static_cast<std::ptrdiff_t>(n));
  }
  return out;
}

std::vector<std::uint8_t> encode_trace_rows(std::uint32_t first, std::span<const TraceRow> rows,
                                            int axes) {
  std::vector<std::uint8_t> out;
  out.reserve(8 + rows.size() * trace_row_bytes(axes));
  Writer w{out};
  w.u32(first);
  w.u32(static_cast<std::uint32_t>(rows.size()));
  for (const TraceRow& r : rows) {
    w.u32(r.job_id);
    w.u32(r.index);
    w.u8(r.flags);
    w.u8(static_cast<std::uint8_t>((r.from_ring ? kFromRing : 0) | (r.enabled ? kEnabled : 0) |
                                   (r.sent ? kSent : 0) | (r.moving ? kMoving : 0)));
    std::uint8_t valid = 0;
    for (int a = 0; a < axes; ++a) valid |= r.actual_valid[a] ? (1u << a) : 0u;
    w.u8(valid);
    w.u8(0);
    w.u64(r.sync);
    w.u64(static_cast<std::uint64_t>(r.time_us));
    for (int a = 0; a < axes; ++a) {
      w.f64(r.p[a]);
      w.f64(r.v[a]);
      w.f64(r.a[a]);
      w.f64(r.j[a]);
      w.u32(static_cast<std::uint32_t>(r.target[a]));
      w.u32(static_cast<std::uint32_t>(r.actual[a]));
    }
  }
  return out;
}

std::vector<std::uint8_t> encode_trace_end(std::uint32_t rows) {
  std::vector<std::uint8_t> out;
  Writer{out}.u32(rows);
  return out;
}

Result<TraceHeader> decode_trace_header(std::span<const std::uint8_t> payload) {
  Reader r{payload};
  if (!r.ok(kHeaderFixed)) {
    return bad("trace header of " + std::to_string(payload.size()) + " bytes, too short");
  }
  const std::uint8_t format = r.u8();
  if (format != kTraceFormat) {
    return bad("trace format " + std::to_string(format) + ", expected " +
               std::to_string(kTraceFormat));
  }
  const int axes = r.u8();
  if (axes < 1 || axes > kMaxAxes) {
    return bad("trace of " + std::to_string(axes) + " axes (1.." + std::to_string(kMaxAxes) + ")");
  }
  r.at += 2;
  TraceHeader h;
  h.period_us = r.u32();
  h.job_id = r.u32();
  h.rows = r.u32();
  h.capacity = r.u32();
  h.dropped = r.u32();
  h.lost = r.u32();
  h.complete = r.u8() != 0;
  for (int a = 0; a < axes; ++a) {
    if (!r.ok(14)) {
      return bad("trace header cut short in axis " + std::to_string(a));
    }
    TraceAxis ax;
    ax.counts_per_mm = r.f64();
    ax.offset_counts = static_cast<std::int32_t>(r.u32());
    ax.sign = r.u8() ? -1 : 1;
    const std::size_t n = r.u8();
    if (!r.ok(n)) {
      return bad("trace header cut short in axis " + std::to_string(a) + "'s name");
    }
    ax.name.assign(payload.begin() + static_cast<std::ptrdiff_t>(r.at),
                   payload.begin() + static_cast<std::ptrdiff_t>(r.at + n));
    r.at += n;
    h.axes.push_back(ax);
  }
  if (r.at != payload.size()) {
    return bad("trace header: " + std::to_string(payload.size() - r.at) + " bytes too many");
  }
  return h;
}

Status decode_trace_rows(std::span<const std::uint8_t> payload, int axes,
                         std::vector<TraceRow>* out) {
  Reader r{payload};
  if (!r.ok(8)) {
    return bad("trace rows: chunk of " + std::to_string(payload.size()) + " bytes, too short");
  }
  const std::uint32_t first = r.u32();
  const std::uint32_t n = r.u32();
  if (first != out->size()) {
    return bad("trace rows: chunk starts at row " + std::to_string(first) + ", expected " +
               std::to_string(out->size()));
  }
  if (payload.size() - 8 != std::size_t{n} * trace_row_bytes(axes)) {
    return bad("trace rows: " + std::to_string(payload.size() - 8) + " bytes for " +
               std::to_string(n) + " rows of " + std::to_string(trace_row_bytes(axes)));
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    TraceRow row;
    row.job_id = r.u32();
    row.index = r.u32();
    row.flags = r.u8();
    const std::uint8_t status = r.u8();
    row.from_ring = status & kFromRing;
    row.enabled = status & kEnabled;
    row.sent = status & kSent;
    row.moving = status & kMoving;
    const std::uint8_t valid = r.u8();
    r.at += 1;
    row.sync = r.u64();
    row.time_us = static_cast<std::int64_t>(r.u64());
    for (int a = 0; a < axes; ++a) {
      row.p[a] = r.f64();
      row.v[a] = r.f64();
      row.a[a] = r.f64();
      row.j[a] = r.f64();
      row.target[a] = static_cast<std::int32_t>(r.u32());
      row.actual[a] = static_cast<std::int32_t>(r.u32());
      row.actual_valid[a] = (valid >> a) & 1u;
    }
    out->push_back(row);
  }
  return Status::ok();
}

std::optional<std::uint32_t> decode_trace_end(std::span<const std::uint8_t> payload) {
  if (payload.size() != 4) return std::nullopt;
  Reader r{payload};
  return r.u32();
}

}  // namespace gantry::daemon::protocol
