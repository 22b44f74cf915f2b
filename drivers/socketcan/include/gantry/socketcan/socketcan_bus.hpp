#pragma once
// can::Bus on a SocketCAN interface (can0 on the robot, vcan0 in tests): the only code in the
// project that touches CAN sockets.
//
// One CAN_RAW socket, non-blocking. Sends never block: a frame the kernel refuses (EAGAIN when the
// socket's send buffer is full, ENOBUFS when the interface's TX queue is full, 10 frames by default
// on real controllers) waits in a bounded user-space queue that flush() retries, and is dropped and
// counted when that queue is full too. Error frames are subscribed to and decoded into BusEvents.
// Receive timestamps are the kernel's software receive stamps, moved onto CLOCK_MONOTONIC.
//
// Every buffer is allocated in open(); send(), flush(), receive() and poll_event() do not allocate.
// One thread owns a bus; the object is not safe to share between threads.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gantry/can/bus.hpp"
#include "gantry/can/filter.hpp"
#include "gantry/can/fixed_queue.hpp"
#include "gantry/can/frame.hpp"
#include "gantry/result.hpp"

namespace gantry::can {

struct SocketCanOptions {
  // Receive filters (id/mask, CAN_RAW_FILTER semantics). Empty: every 11-bit frame. Extended-id
  // frames are never delivered; the project does not use them.
  std::vector<Filter> filters;
  // Subscribe to error frames (CAN_RAW_ERR_FILTER) with this class mask; 0 disables them.
  // The default is every class (CAN_ERR_MASK).
  std::uint32_t error_mask = 0x1FFFFFFF;
  std::size_t tx_queue_capacity = 64;  // user-space TX queue, frames
  // Decoded error frames waiting in poll_event(), and data frames read while looking for one.
  std::size_t event_capacity = 32;
  std::size_t rx_stash_capacity = 64;
  bool receive_own = false;      // CAN_RAW_RECV_OWN_MSGS: also receive the frames this socket sent
  bool loopback = true;          // CAN_RAW_LOOPBACK: other sockets on this host see our frames
  int send_buffer_bytes = 0;     // SO_SNDBUF; 0 keeps the kernel default
  int receive_buffer_bytes = 0;  // SO_RCVBUF; 0 keeps the kernel default
  bool require_up = true;        // refuse an interface that is administratively down
};

// Counters beyond can::BusCounters that only a socket has.
struct SocketCanStats {
  std::uint64_t eagain = 0;       // sends refused because the socket send buffer was full
  std::uint64_t tx_errors = 0;    // sends that failed for another reason (frame dropped)
  int last_tx_errno = 0;          // errno of the last such failure (ENETDOWN, ...)
  std::uint64_t rx_errors = 0;    // recvmsg failures other than EAGAIN
  std::uint64_t events_lost = 0;  // decoded error frames lost because event_capacity was full
  std::uint64_t ignored = 0;      // received frames the project cannot use (CAN FD, extended)
};

class SocketCanBus final : public Bus {
 public:
  // The bus on `interface`, or why it cannot be opened: the code, and a complete sentence for a
  // log or a CLI that names the interface (with errno's text where a system call failed).
  //   kBadInput     the name is empty or longer than IFNAMSIZ - 1; the interface is not a CAN
  //                 device; an option the kernel rejects (too many filters, ...)
  //   kUnsupported  the kernel has no AF_CAN / CAN_RAW (see docs/vcan.md)
  //   kNotFound     no network interface of that name
  //   kUnavailable  the interface is down (and require_up was set)
  //   kSystem       any other system call failure
  static Result<std::unique_ptr<SocketCanBus>> open(std::string_view interface,
                                                    const SocketCanOptions& options = {});

  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  SendResult send(const Frame& frame) override;
  void flush() override;
  std::optional<ReceivedFrame> receive() override;
  std::optional<BusEvent> poll_event() override;
  BusCounters counters() const override { return counters_; }
  // The socket: POLLIN when a frame or an error frame waits, POLLOUT when a queued frame may go.
  int fd() const override { return fd_; }

  // Closes the socket now (the destructor does it otherwise); every later call is a no-op.
  void close();
  bool is_open() const { return fd_ >= 0; }

  const std::string& interface_name() const { return name_; }
  int interface_index() const { return ifindex_; }
  std::size_t tx_queue_size() const { return tx_.size(); }
  // Forgets the queued frames, e.g. after a bus-off (CANOPEN.md failure mode 4); returns how many.
  std::size_t discard_tx_queue();
  const SocketCanStats& stats() const { return stats_; }

 private:
  SocketCanBus(int fd, std::string name, int ifindex, const SocketCanOptions& options);

  enum class Read { kNothing, kFrame, kEvent, kSkipped };
  // Reads one datagram; a data frame goes to *out, an error frame to the event queue, anything the
  // project cannot use is counted and skipped.
  Read read_one(ReceivedFrame* out);
  // One write attempt: 0 on success, else the errno.
  int write_one(const Frame& frame);

  int fd_ = -1;
  std::string name_;
  int ifindex_ = 0;
  BusCounters counters_;
  SocketCanStats stats_;
  std::uint32_t kernel_drops_ = 0;  // last SO_RXQ_OVFL value
  // CLOCK_REALTIME - CLOCK_MONOTONIC, to move the kernel's receive stamps onto the monotonic
  // clock; re-measured every 100 ms so that a clock step or slew is followed.
  std::int64_t realtime_offset_ns_ = 0;
  std::int64_t offset_measured_at_ns_ = 0;
  bool offset_valid_ = false;
  FixedQueue<Frame> tx_;
  FixedQueue<BusEvent> events_;
  FixedQueue<ReceivedFrame> stash_;
};

}  // namespace gantry::can
