#pragma once
// SDO client: expedited download (1/2/4 bytes... any of 1..4), expedited and segmented upload, with
// timeouts and retries. One transfer is in flight per node; further requests to the same node wait
// in that node's queue, so a configuration sequence never confuses two answers from one server.
// Not for the cyclic path: it allocates (queues, upload buffers, messages).

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "gantry/can/frame.hpp"
#include "gantry/can/frame_sink.hpp"

namespace gantry::canopen {

enum class SdoStatus : std::uint8_t {
  kOk,
  kAborted,        // the server answered with an abort; abort_code says why
  kTimeout,        // no answer after every retry; abort_code = 0x05040000 (what the client sent)
  kProtocolError,  // the server answered something that does not fit; abort_code = what we sent
  kCancelled,      // cancel() or the queue was dropped
};

const char* to_string(SdoStatus status);

struct SdoResult {
  SdoStatus status = SdoStatus::kOk;
  std::uint8_t node = 0;
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  bool upload = false;  // read (true) or write (false)
  std::uint32_t abort_code = 0;
  int attempts = 0;
  std::vector<std::uint8_t> data;  // uploaded bytes
  // Names node, direction, index and subindex, and the reason: ready for a log or an error reply.
  std::string message;

  bool ok() const { return status == SdoStatus::kOk; }
  // Little-endian value of the first (up to) 4 uploaded bytes.
  std::uint32_t as_u32() const;
  // Same, sign-extended from the uploaded size (an I8 of 0xFD reads as -3).
  std::int32_t as_i32() const;
  std::string as_string() const;
};

struct SdoClientConfig {
  // Drives are slow right after boot; 0.5-1 s and a couple of retries is what survives that.
  std::int64_t timeout_ns = 500'000'000;
  int retries = 2;  // extra attempts after the first one
  std::size_t max_upload_bytes = 4096;
};

class SdoClient {
 public:
  using Callback = std::function<void(const SdoResult&)>;

  explicit SdoClient(const SdoClientConfig& config = {});
  ~SdoClient();
  SdoClient(const SdoClient&) = delete;
  SdoClient& operator=(const SdoClient&) = delete;

  // Queue a write of `size` (1..4) little-endian bytes of `value`. The request goes out at the
  // next poll()/on_frame() once the node has nothing else in flight. False for a bad node or size.
  bool download(std::uint8_t node, std::uint16_t index, std::uint8_t subindex, std::uint32_t value,
                std::uint8_t size, Callback done);
  // Queue a read; the server picks expedited or segmented.
  bool upload(std::uint8_t node, std::uint16_t index, std::uint8_t subindex, Callback done);

  // Feed every received frame; returns true if it was an SDO response for a node with a transfer
  // in flight. May send the next segment request or start the next queued transfer.
  bool on_frame(const can::Frame& frame, std::int64_t now, can::FrameSink& out);
  // Starts queued transfers and handles timeouts/retries.
  void poll(std::int64_t now, can::FrameSink& out);

  // Drops everything queued or in flight for a node (each callback gets kCancelled); an abort
  // goes out for the transfer in flight if `out` is given.
  void cancel(std::uint8_t node, std::int64_t now, can::FrameSink* out = nullptr);

  bool busy(std::uint8_t node) const;                   // a transfer in flight
  std::size_t pending(std::uint8_t node) const;         // in flight + queued
  std::uint64_t timeouts() const { return timeouts_; }  // attempts that timed out (incl. retried)
  const SdoClientConfig& config() const { return config_; }

 private:
  struct Transfer {
    std::uint16_t index = 0;
    std::uint8_t subindex = 0;
    bool upload = false;
    std::uint32_t value = 0;
    std::uint8_t size = 0;
    Callback done;
  };
  enum class Phase : std::uint8_t { kIdle, kInitiate, kSegment };
  struct Channel {
    std::deque<Transfer> queue;  // front() is the one in flight when phase != kIdle
    Phase phase = Phase::kIdle;
    std::int64_t deadline = 0;
    int attempts = 0;
    bool toggle = false;
    bool size_known = false;
    std::uint32_t expected_size = 0;
    std::vector<std::uint8_t> buffer;
    can::Frame last_request;
  };

  Channel& channel(std::uint8_t node);
  void begin(std::uint8_t node, Channel& ch, std::int64_t now, can::FrameSink& out);
  void send_request(std::uint8_t node, Channel& ch, const can::Frame& f, std::int64_t now,
                    can::FrameSink& out);
  void finish(std::uint8_t node, Channel& ch, SdoStatus status, std::uint32_t abort_code,
              const char* detail);
  void send_abort(std::uint8_t node, const Transfer& t, std::uint32_t code, can::FrameSink& out);

  SdoClientConfig config_;
  std::unique_ptr<Channel> channels_[128];
  std::vector<std::uint8_t> nodes_;  // nodes with a channel, so poll() does not scan all 127
  std::uint64_t timeouts_ = 0;
};

}  // namespace gantry::canopen
