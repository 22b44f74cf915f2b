#include "gantry/canopen/sdo_client.hpp"

#include <cstdio>
#include <utility>

#include "gantry/canopen/cia301.hpp"
#include "gantry/canopen/cob_id.hpp"
#include "gantry/canopen/sdo_abort.hpp"

namespace gantry::canopen {

namespace {
using namespace sdo;  // command specifiers and flags of byte 0 (cia301.hpp)

can::Frame sdo_frame(std::uint8_t node, std::uint8_t command, std::uint16_t index,
                     std::uint8_t subindex) {
  can::Frame f;
  f.id = kCobSdoRequest + node;
  f.len = 8;
  f.data[0] = command;
  can::put_u16(&f.data[1], index);
  f.data[3] = subindex;
  return f;
}
}  // namespace

const char* to_string(SdoStatus status) {
  switch (status) {
    case SdoStatus::kOk:
      return "ok";
    case SdoStatus::kAborted:
      return "aborted";
    case SdoStatus::kTimeout:
      return "timeout";
    case SdoStatus::kProtocolError:
      return "protocol error";
    case SdoStatus::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

std::uint32_t SdoResult::as_u32() const {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < data.size() && i < 4; ++i) v |= std::uint32_t{data[i]} << (8 * i);
  return v;
}

std::int32_t SdoResult::as_i32() const {
  const std::uint32_t v = as_u32();
  const std::size_t n = data.size() < 4 ? data.size() : 4;
  if (n == 0 || n == 4) return static_cast<std::int32_t>(v);
  const std::uint32_t sign = 1u << (8 * n - 1);
  const std::uint32_t mask = (1u << (8 * n)) - 1;
  return static_cast<std::int32_t>((v & sign) ? (v | ~mask) : v);
}

std::string SdoResult::as_string() const {
  std::string s(data.begin(), data.end());
  // Visible strings are often padded with NULs by the server.
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

SdoClient::SdoClient(const SdoClientConfig& config) : config_(config) { nodes_.reserve(128); }
SdoClient::~SdoClient() = default;

SdoClient::Channel& SdoClient::channel(std::uint8_t node) {
  if (!channels_[node]) {
    channels_[node] = std::make_unique<Channel>();
    nodes_.push_back(node);
  }
  return *channels_[node];
}

bool SdoClient::download(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                         std::uint32_t value, std::uint8_t size, Callback done) {
  if (!is_valid_node_id(node) || size < 1 || size > 4) return false;
  channel(node).queue.push_back({index, subindex, false, value, size, std::move(done)});
  return true;
}

bool SdoClient::upload(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                       Callback done) {
  if (!is_valid_node_id(node)) return false;
  channel(node).queue.push_back({index, subindex, true, 0, 0, std::move(done)});
  return true;
}

bool SdoClient::busy(std::uint8_t node) const {
  return node < 128 && channels_[node] && channels_[node]->phase != Phase::kIdle;
}

std::size_t SdoClient::pending(std::uint8_t node) const {
  return node < 128 && channels_[node] ? channels_[node]->queue.size() : 0;
}

void SdoClient::send_request(std::uint8_t, Channel& ch, const can::Frame& f, std::int64_t now,
                             can::FrameSink& out) {
  ch.last_request = f;
  ch.deadline = now + config_.timeout_ns;
  out.push(f);
}

void SdoClient::begin(std::uint8_t node, Channel& ch, std::int64_t now, can::FrameSink& out) {
  const Transfer& t = ch.queue.front();
  ++ch.attempts;
  ch.phase = Phase::kInitiate;
  ch.toggle = false;
  ch.size_known = false;
  ch.expected_size = 0;
  ch.buffer.clear();
  if (t.upload) {
    send_request(node, ch, sdo_frame(node, kCcsUploadInitiate, t.index, t.subindex), now, out);
  } else {
    const auto n = static_cast<std::uint8_t>(4 - t.size);
    auto f = sdo_frame(node,
                       static_cast<std::uint8_t>(kCcsDownloadInitiate | expedited_unused_bits(n) |
                                                 kExpedited | kSizeIndicated),
                       t.index, t.subindex);
    for (std::uint8_t i = 0; i < t.size; ++i) {
      f.data[4 + i] = static_cast<std::uint8_t>(t.value >> (8 * i));
    }
    send_request(node, ch, f, now, out);
  }
}

void SdoClient::send_abort(std::uint8_t node, const Transfer& t, std::uint32_t code,
                           can::FrameSink& out) {
  auto f = sdo_frame(node, kAbort, t.index, t.subindex);
  can::put_u32(&f.data[4], code);
  out.push(f);
}

void SdoClient::finish(std::uint8_t node, Channel& ch, SdoStatus status, std::uint32_t abort_code,
                       const char* detail) {
  Transfer t = std::move(ch.queue.front());
  ch.queue.pop_front();
  SdoResult r;
  r.status = status;
  r.node = node;
  r.index = t.index;
  r.subindex = t.subindex;
  r.upload = t.upload;
  r.abort_code = abort_code;
  r.attempts = ch.attempts;
  r.data = std::move(ch.buffer);
  ch.buffer.clear();
  ch.phase = Phase::kIdle;
  ch.attempts = 0;

  char head[64];
  std::snprintf(head, sizeof head, "SDO %s of 0x%04X:%02X on node %u", t.upload ? "read" : "write",
                t.index, t.subindex, node);
  r.message = head;
  char tail[160];
  switch (status) {
    case SdoStatus::kOk:
      r.message += ": ok";
      break;
    case SdoStatus::kAborted:
      std::snprintf(tail, sizeof tail, ": aborted by the node, 0x%08X %s", abort_code,
                    sdo_abort_text(abort_code));
      r.message += tail;
      break;
    case SdoStatus::kTimeout:
      std::snprintf(tail, sizeof tail, ": no answer within %lld ms after %d attempt(s)",
                    static_cast<long long>(config_.timeout_ns / 1'000'000), r.attempts);
      r.message += tail;
      break;
    case SdoStatus::kProtocolError:
      std::snprintf(tail, sizeof tail, ": protocol error, %s (sent abort 0x%08X %s)", detail,
                    abort_code, sdo_abort_text(abort_code));
      r.message += tail;
      break;
    case SdoStatus::kCancelled:
      r.message += ": cancelled";
      break;
  }
  if (t.done) t.done(r);
}

bool SdoClient::on_frame(const can::Frame& frame, std::int64_t now, can::FrameSink& out) {
  if (frame.rtr || function_code(frame.id) != kCobSdoResponse) return false;
  const std::uint8_t node = node_of(frame.id);
  if (!is_valid_node_id(node) || !channels_[node]) return false;
  Channel& ch = *channels_[node];
  if (ch.phase == Phase::kIdle || frame.len < 8) return false;
  const Transfer& t = ch.queue.front();
  const std::uint8_t cmd = frame.data[0];
  const bool mux_matches = can::get_u16(&frame.data[1]) == t.index && frame.data[3] == t.subindex;

  if (cmd == kAbort) {
    // An abort for a different object is a leftover of an earlier exchange; ignore it.
    if (ch.phase == Phase::kInitiate && !mux_matches) return true;
    finish(node, ch, SdoStatus::kAborted, can::get_u32(&frame.data[4]), "");
    poll(now, out);
    return true;
  }

  auto protocol_error = [&](std::uint32_t code, const char* why) {
    send_abort(node, ch.queue.front(), code, out);
    finish(node, ch, SdoStatus::kProtocolError, code, why);
    poll(now, out);
  };

  if (ch.phase == Phase::kInitiate) {
    if (!mux_matches) return true;  // stale answer to an earlier attempt of another object
    if (!t.upload) {
      if ((cmd & kSpecifierMask) != kScsDownloadInitiate) {
        protocol_error(sdo_abort::kCommandUnknown, "unexpected answer to a download");
        return true;
      }
      finish(node, ch, SdoStatus::kOk, 0, "");
      poll(now, out);
      return true;
    }
    if ((cmd & kSpecifierMask) != kScsUploadInitiate) {
      protocol_error(sdo_abort::kCommandUnknown, "unexpected answer to an upload");
      return true;
    }
    if (cmd & kExpedited) {
      // Without the size bit the server did not say how many bytes are valid; take all four.
      const std::size_t n = (cmd & kSizeIndicated) ? 4 - expedited_unused(cmd) : 4;
      ch.buffer.assign(frame.data.begin() + 4, frame.data.begin() + 4 + static_cast<long>(n));
      finish(node, ch, SdoStatus::kOk, 0, "");
      poll(now, out);
      return true;
    }
    ch.size_known = (cmd & kSizeIndicated) != 0;
    ch.expected_size = ch.size_known ? can::get_u32(&frame.data[4]) : 0;
    if (ch.size_known && ch.expected_size > config_.max_upload_bytes) {
      protocol_error(sdo_abort::kOutOfMemory, "announced size exceeds the client's limit");
      return true;
    }
    ch.phase = Phase::kSegment;
    ch.toggle = false;
    auto f = sdo_frame(node, kCcsUploadSegment, 0, 0);
    f.data[1] = f.data[2] = f.data[3] = 0;
    send_request(node, ch, f, now, out);
    return true;
  }

  // Segment phase: byte 0 = 000 t nnn c, bytes 1..7 data.
  if ((cmd & kSpecifierMask) != kScsUploadSegment) {
    protocol_error(sdo_abort::kCommandUnknown, "unexpected answer to a segment request");
    return true;
  }
  const bool toggle = (cmd & kToggle) != 0;
  if (toggle != ch.toggle) {
    protocol_error(sdo_abort::kToggleBit, "segment toggle bit did not alternate");
    return true;
  }
  const std::size_t unused = segment_unused(cmd);
  const bool last = (cmd & kNoMoreSegments) != 0;
  ch.buffer.insert(ch.buffer.end(), frame.data.begin() + 1,
                   frame.data.begin() + 1 + static_cast<long>(7 - unused));
  if (ch.buffer.size() > config_.max_upload_bytes) {
    protocol_error(sdo_abort::kOutOfMemory, "upload longer than the client's limit");
    return true;
  }
  if (last) {
    if (ch.size_known && ch.buffer.size() != ch.expected_size) {
      protocol_error(sdo_abort::kLengthMismatch, "segments do not add up to the announced size");
      return true;
    }
    finish(node, ch, SdoStatus::kOk, 0, "");
    poll(now, out);
    return true;
  }
  ch.toggle = !ch.toggle;
  auto f = sdo_frame(node, static_cast<std::uint8_t>(kCcsUploadSegment | (ch.toggle ? kToggle : 0)),
                     0, 0);
  send_request(node, ch, f, now, out);
  return true;
}

void SdoClient::poll(std::int64_t now, can::FrameSink& out) {
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const std::uint8_t node = nodes_[i];
    Channel& ch = *channels_[node];
    if (ch.phase != Phase::kIdle && now >= ch.deadline) {
      ++timeouts_;
      if (ch.attempts <= config_.retries) {
        // Start the whole transfer again: after a lost segment the server's toggle state is
        // unknown, and a fresh initiate resets it on every server we know of.
        begin(node, ch, now, out);
      } else {
        send_abort(node, ch.queue.front(), sdo_abort::kTimeout, out);
        finish(node, ch, SdoStatus::kTimeout, sdo_abort::kTimeout, "");
      }
    }
    if (ch.phase == Phase::kIdle && !ch.queue.empty()) begin(node, ch, now, out);
  }
}

void SdoClient::cancel(std::uint8_t node, std::int64_t, can::FrameSink* out) {
  if (!is_valid_node_id(node) || !channels_[node]) return;
  Channel& ch = *channels_[node];
  if (ch.phase != Phase::kIdle && out) {
    send_abort(node, ch.queue.front(), sdo_abort::kGeneralError, *out);
  }
  // Bounded by the count at entry: a callback that queues a new request must not be cancelled
  // by the same call (nor loop forever).
  for (std::size_t n = ch.queue.size(); n > 0 && !ch.queue.empty(); --n) {
    finish(node, ch, SdoStatus::kCancelled, 0, "");
  }
}

}  // namespace gantry::canopen
