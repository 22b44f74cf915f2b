#include "gantry/sim/sdo_server.hpp"

#include <algorithm>

#include "gantry/canopen/cob_id.hpp"

namespace gantry::sim {

namespace {
namespace sdo = canopen::sdo;
}  // namespace

void SdoServer::abort_transfers() {
  upload_ = UploadTransfer{};
  download_ = DownloadTransfer{};
}

std::optional<can::Frame> SdoServer::on_request(const can::Frame& req, std::uint32_t injected_abort,
                                                std::int64_t now_ns, can::FrameSink& out) {
  // Not a SDO request: a real server would not answer either.
  if (req.len != 8) return std::nullopt;
  const std::uint8_t ccs = req.data[0] & sdo::kSpecifierMask;
  const std::uint16_t index = can::get_u16(&req.data[1]);
  const std::uint8_t sub = req.data[3];
  if (injected_abort != 0 && ccs != sdo::kAbort) {
    upload_.active = false;
    download_.active = false;
    return abort_frame(index, sub, injected_abort);
  }
  switch (ccs) {
    case sdo::kCcsDownloadSegment:
      upload_.active = false;
      if (download_.active) return download_segment(req, now_ns, out);
      return abort_frame(0, 0, sdo_abort::kCommandUnknown);
    case sdo::kCcsDownloadInitiate:
      upload_.active = false;
      download_.active = false;
      return download(req, now_ns, out);
    case sdo::kCcsUploadInitiate:
      upload_.active = false;
      download_.active = false;
      return upload(req);
    case sdo::kCcsUploadSegment:
      download_.active = false;
      return upload_segment(req);
    case sdo::kAbort:
      upload_.active = false;  // the client aborted: no answer
      download_.active = false;
      return std::nullopt;
    default:
      // Block transfers and reserved specifiers.
      upload_.active = false;
      download_.active = false;
      return abort_frame(index, sub, sdo_abort::kCommandUnknown);
  }
}

can::Frame SdoServer::abort_frame(std::uint16_t index, std::uint8_t sub, std::uint32_t code) const {
  can::Frame f;
  f.id = canopen::kCobSdoResponse + node_id_;
  f.len = 8;
  f.data[0] = sdo::kAbort;
  can::put_u16(&f.data[1], index);
  f.data[3] = sub;
  can::put_u32(&f.data[4], code);
  return f;
}

can::Frame SdoServer::response(std::uint8_t command, std::uint16_t index, std::uint8_t sub) const {
  can::Frame f;
  f.id = canopen::kCobSdoResponse + node_id_;
  f.len = 8;
  f.data[0] = command;
  can::put_u16(&f.data[1], index);
  f.data[3] = sub;
  return f;
}

// Checks and stores a value written by SDO (expedited, or the end of a segmented download).
can::Frame SdoServer::commit(std::uint16_t index, std::uint8_t sub, std::size_t size,
                             std::uint32_t raw, std::int64_t now_ns, can::FrameSink& out) {
  Entry* e = od_.find(index, sub);
  const std::int64_t value = e ? ObjectDictionary::decode(e->type, raw) : 0;
  std::uint32_t code = od_.check_write(index, sub, size, value);
  if (code == 0) code = target_.validate_write(*e, value);
  if (code != 0) return abort_frame(index, sub, code);
  target_.store(*e, value, now_ns, out);
  return response(sdo::kScsDownloadInitiate, index, sub);
}

can::Frame SdoServer::download(const can::Frame& req, std::int64_t now_ns, can::FrameSink& out) {
  const std::uint8_t cmd = req.data[0];
  const std::uint16_t index = can::get_u16(&req.data[1]);
  const std::uint8_t sub = req.data[3];
  const bool expedited = cmd & sdo::kExpedited;
  const bool size_indicated = cmd & sdo::kSizeIndicated;
  if (expedited) {
    const std::size_t size = size_indicated ? 4 - sdo::expedited_unused(cmd) : 0;
    return commit(index, sub, size, can::get_u32(&req.data[4]), now_ns, out);
  }
  // Segmented download: what can be judged before the data comes is judged now.
  const std::size_t size = size_indicated ? can::get_u32(&req.data[4]) : 0;
  const Entry* e = od_.find(index, sub);
  std::uint32_t code = od_.check_write(index, sub, size, e ? e->min : 0);
  if (code != 0) return abort_frame(index, sub, code);
  download_ = DownloadTransfer{true, index, sub, size, {}, 0, false};
  return response(sdo::kScsDownloadInitiate, index, sub);
}

can::Frame SdoServer::download_segment(const can::Frame& req, std::int64_t now_ns,
                                       can::FrameSink& out) {
  const std::uint8_t cmd = req.data[0];
  const bool toggle = cmd & sdo::kToggle;
  if (toggle != download_.toggle) {
    download_.active = false;
    return abort_frame(download_.index, download_.sub, sdo_abort::kToggleBit);
  }
  const std::size_t n = 7 - sdo::segment_unused(cmd);
  if (download_.received + n > download_.data.size()) {
    // Longer than any object of this dictionary that can be written.
    download_.active = false;
    return abort_frame(download_.index, download_.sub, sdo_abort::kLengthMismatch);
  }
  std::copy_n(req.data.begin() + 1, n, download_.data.begin() + download_.received);
  download_.received += n;
  download_.toggle = !toggle;
  const can::Frame ack = response(
      static_cast<std::uint8_t>(sdo::kScsDownloadSegment | (toggle ? sdo::kToggle : 0)), 0, 0);
  if ((cmd & sdo::kNoMoreSegments) == 0) return ack;
  download_.active = false;
  const Entry* e = od_.find(download_.index, download_.sub);
  const std::size_t expected = e ? e->size() : 0;
  if ((download_.size != 0 && download_.size != download_.received) ||
      download_.received != expected) {
    return abort_frame(download_.index, download_.sub, sdo_abort::kLengthMismatch);
  }
  std::uint32_t raw = 0;
  for (std::size_t i = 0; i < download_.received && i < 4; ++i) {
    raw |= static_cast<std::uint32_t>(download_.data[i]) << (8 * i);
  }
  const can::Frame r = commit(download_.index, download_.sub, 0, raw, now_ns, out);
  return r.data[0] == sdo::kAbort ? r : ack;
}

can::Frame SdoServer::upload(const can::Frame& req) {
  const std::uint16_t index = can::get_u16(&req.data[1]);
  const std::uint8_t sub = req.data[3];
  if (const std::uint32_t code = od_.check_read(index, sub); code != 0) {
    return abort_frame(index, sub, code);
  }
  const Entry& e = *od_.find(index, sub);
  can::Frame f;
  f.id = canopen::kCobSdoResponse + node_id_;
  f.len = 8;
  can::put_u16(&f.data[1], index);
  f.data[3] = sub;
  if (e.type == DataType::kString && e.text.size() > 4) {
    upload_ = UploadTransfer{true, index, sub, e.text, 0, false};
    f.data[0] = sdo::kScsUploadInitiate | sdo::kSizeIndicated;
    can::put_u32(&f.data[4], static_cast<std::uint32_t>(e.text.size()));
    return f;
  }
  const std::size_t n = e.size();
  f.data[0] =
      static_cast<std::uint8_t>(sdo::kScsUploadInitiate | sdo::kExpedited | sdo::kSizeIndicated |
                                sdo::expedited_unused_bits(static_cast<std::uint8_t>(4 - n)));
  if (e.type == DataType::kString) {
    std::copy(e.text.begin(), e.text.end(), f.data.begin() + 4);
  } else {
    can::put_u32(&f.data[4], ObjectDictionary::encode(e.type, e.value));
  }
  return f;
}

can::Frame SdoServer::upload_segment(const can::Frame& req) {
  if (!upload_.active) return abort_frame(0, 0, sdo_abort::kCommandUnknown);
  const bool toggle = req.data[0] & sdo::kToggle;
  if (toggle != upload_.toggle) {
    upload_.active = false;
    return abort_frame(upload_.index, upload_.sub, sdo_abort::kToggleBit);
  }
  const std::size_t left = upload_.data.size() - upload_.offset;
  const std::size_t chunk = std::min<std::size_t>(7, left);
  const bool last = chunk == left;
  can::Frame f;
  f.id = canopen::kCobSdoResponse + node_id_;
  f.len = 8;
  f.data[0] =
      static_cast<std::uint8_t>(sdo::kScsUploadSegment | (toggle ? sdo::kToggle : 0) |
                                sdo::segment_unused_bits(static_cast<std::uint8_t>(7 - chunk)) |
                                (last ? sdo::kNoMoreSegments : 0));
  std::copy_n(upload_.data.begin() + static_cast<std::ptrdiff_t>(upload_.offset), chunk,
              f.data.begin() + 1);
  upload_.offset += chunk;
  upload_.toggle = !toggle;
  if (last) upload_.active = false;
  return f;
}

}  // namespace gantry::sim
