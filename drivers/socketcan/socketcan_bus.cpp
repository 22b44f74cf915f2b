#include "gantry/socketcan/socketcan_bus.hpp"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <net/if_arp.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <utility>

#include "gantry/socketcan/error_frame.hpp"

namespace gantry::can {

namespace {

std::int64_t to_ns(const timespec& ts) {
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return to_ns(ts);
}

// CLOCK_REALTIME - CLOCK_MONOTONIC, read between two monotonic reads. Where clock_gettime is a
// real system call (user-mode Linux has no vDSO) the thread can be preempted between the reads, so
// the tightest of a few brackets is kept.
std::int64_t measure_realtime_offset() {
  std::int64_t best = 0;
  std::int64_t best_width = std::numeric_limits<std::int64_t>::max();
  for (int i = 0; i < 4; ++i) {
    const std::int64_t m1 = clock_ns(CLOCK_MONOTONIC);
    const std::int64_t r = clock_ns(CLOCK_REALTIME);
    const std::int64_t m2 = clock_ns(CLOCK_MONOTONIC);
    if (m2 - m1 < best_width) {
      best_width = m2 - m1;
      best = r - (m1 + (m2 - m1) / 2);
    }
    if (best_width < 20'000) break;
  }
  return best;
}

std::string errno_text(int err) { return std::string(std::strerror(err)); }

// Closes the descriptor unless ownership was handed on.
struct FdGuard {
  int fd;
  ~FdGuard() {
    if (fd >= 0) ::close(fd);
  }
  int release() { return std::exchange(fd, -1); }
};

}  // namespace

Result<std::unique_ptr<SocketCanBus>> SocketCanBus::open(std::string_view interface,
                                                         const SocketCanOptions& options) {
  const std::string name(interface);
  if (name.empty() || name.size() >= IFNAMSIZ) {
    return Error{ErrorCode::kBadInput, "CAN interface name '" + name +
                                           "' is empty or longer than " +
                                           std::to_string(IFNAMSIZ - 1) + " characters"};
  }

  FdGuard sock{::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW)};
  if (sock.fd < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT) {
      return Error{
          ErrorCode::kUnsupported,
          "cannot open CAN interface '" + name +
              "': this kernel has no CAN support (socket(AF_CAN) failed: " + errno_text(err) +
              "); load the 'can' module, or run the vcan tests in user-mode Linux "
              "(see docs/vcan.md)"};
    }
    if (err == EPROTONOSUPPORT) {
      return Error{ErrorCode::kUnsupported,
                   "cannot open CAN interface '" + name +
                       "': the kernel has AF_CAN but no CAN_RAW protocol (" + errno_text(err) +
                       "); load it with 'modprobe can-raw' (see docs/vcan.md)"};
    }
    return Error{ErrorCode::kSystem,
                 "cannot open CAN interface '" + name + "': socket: " + errno_text(err)};
  }

  ifreq ifr{};
  std::memcpy(ifr.ifr_name, name.c_str(), name.size() + 1);
  if (::ioctl(sock.fd, SIOCGIFINDEX, &ifr) < 0) {
    const int err = errno;
    if (err == ENODEV) {
      return Error{ErrorCode::kNotFound,
                   "CAN interface '" + name +
                       "' does not exist (for a virtual one: ip link add dev " + name +
                       " type vcan && ip link set up " + name + ")"};
    }
    return Error{ErrorCode::kSystem, "cannot look up interface '" + name + "': " + errno_text(err)};
  }
  const int ifindex = ifr.ifr_ifindex;

  if (::ioctl(sock.fd, SIOCGIFHWADDR, &ifr) < 0) {
    const int err = errno;
    return Error{ErrorCode::kSystem,
                 "cannot read the type of interface '" + name + "': " + errno_text(err)};
  }
  if (ifr.ifr_hwaddr.sa_family != ARPHRD_CAN) {
    return Error{ErrorCode::kBadInput, "interface '" + name +
                                           "' is not a CAN interface (link type " +
                                           std::to_string(ifr.ifr_hwaddr.sa_family) + ")"};
  }

  if (::ioctl(sock.fd, SIOCGIFFLAGS, &ifr) < 0) {
    const int err = errno;
    return Error{ErrorCode::kSystem,
                 "cannot read the flags of interface '" + name + "': " + errno_text(err)};
  }
  if (options.require_up && !(ifr.ifr_flags & IFF_UP)) {
    return Error{ErrorCode::kUnavailable,
                 "CAN interface '" + name + "' is down (ip link set up " + name + ")"};
  }

  auto set = [&](int level, int opt, const void* value, socklen_t len, const char* what,
                 ErrorCode code) -> std::optional<Error> {
    if (::setsockopt(sock.fd, level, opt, value, len) == 0) return std::nullopt;
    const int err = errno;
    return Error{code, "cannot set " + std::string(what) + " on CAN interface '" + name +
                           "': " + errno_text(err)};
  };

  // Extended ids and CAN FD are never delivered: CAN_EFF_FLAG in every mask makes the kernel drop
  // extended frames before they cost a wake-up.
  std::vector<can_filter> filters;
  if (options.filters.empty()) {
    filters.push_back({0, CAN_EFF_FLAG});
  } else {
    if (options.filters.size() > CAN_RAW_FILTER_MAX) {
      return Error{ErrorCode::kBadInput, "too many receive filters for '" + name + "' (" +
                                             std::to_string(options.filters.size()) +
                                             ", the kernel allows " +
                                             std::to_string(CAN_RAW_FILTER_MAX) + ")"};
    }
    for (const Filter& f : options.filters) {
      filters.push_back({f.id & CAN_SFF_MASK, (f.mask & CAN_SFF_MASK) | CAN_EFF_FLAG});
    }
  }
  if (auto e = set(SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                   static_cast<socklen_t>(filters.size() * sizeof(can_filter)), "receive filters",
                   ErrorCode::kBadInput)) {
    return *e;
  }

  const can_err_mask_t err_mask = options.error_mask & CAN_ERR_MASK;
  if (auto e = set(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask,
                   "the error frame filter", ErrorCode::kBadInput)) {
    return *e;
  }
  const int loopback = options.loopback ? 1 : 0;
  if (auto e = set(SOL_CAN_RAW, CAN_RAW_LOOPBACK, &loopback, sizeof loopback, "CAN_RAW_LOOPBACK",
                   ErrorCode::kBadInput)) {
    return *e;
  }
  const int own = options.receive_own ? 1 : 0;
  if (auto e = set(SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own, "CAN_RAW_RECV_OWN_MSGS",
                   ErrorCode::kBadInput)) {
    return *e;
  }
  if (options.send_buffer_bytes > 0) {
    if (auto e = set(SOL_SOCKET, SO_SNDBUF, &options.send_buffer_bytes,
                     sizeof options.send_buffer_bytes, "SO_SNDBUF", ErrorCode::kBadInput)) {
      return *e;
    }
  }
  if (options.receive_buffer_bytes > 0) {
    if (auto e = set(SOL_SOCKET, SO_RCVBUF, &options.receive_buffer_bytes,
                     sizeof options.receive_buffer_bytes, "SO_RCVBUF", ErrorCode::kBadInput)) {
      return *e;
    }
  }
  // Kernel software receive stamps (CLOCK_REALTIME; converted in read_one) and the socket's
  // receive-queue drop count, which is the only way to learn that the kernel discarded frames.
  const int on = 1;
  if (auto e =
          set(SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on, "SO_TIMESTAMPNS", ErrorCode::kSystem)) {
    return *e;
  }
  if (auto e = set(SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on, "SO_RXQ_OVFL", ErrorCode::kSystem)) {
    return *e;
  }

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  if (::bind(sock.fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0) {
    const int err = errno;
    return Error{err == ENODEV ? ErrorCode::kNotFound : ErrorCode::kSystem,
                 "cannot bind to CAN interface '" + name + "': " + errno_text(err)};
  }

  return std::unique_ptr<SocketCanBus>(new SocketCanBus(sock.release(), name, ifindex, options));
}

SocketCanBus::SocketCanBus(int fd, std::string name, int ifindex, const SocketCanOptions& options)
    : fd_(fd),
      name_(std::move(name)),
      ifindex_(ifindex),
      tx_(options.tx_queue_capacity),
      events_(options.event_capacity),
      stash_(options.rx_stash_capacity) {}

SocketCanBus::~SocketCanBus() { close(); }

void SocketCanBus::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::size_t SocketCanBus::discard_tx_queue() {
  const std::size_t n = tx_.size();
  tx_.clear();
  counters_.dropped += n;
  return n;
}

int SocketCanBus::write_one(const Frame& frame) {
  if (frame.len > CAN_MAX_DLEN) return EINVAL;
  can_frame cf{};
  cf.can_id = (frame.id & CAN_SFF_MASK) | (frame.rtr ? CAN_RTR_FLAG : 0u);
  cf.len = frame.len;
  std::memcpy(cf.data, frame.data.data(), frame.len);
  const ssize_t n = ::send(fd_, &cf, sizeof cf, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof cf)) return 0;
  return n < 0 ? errno : EIO;
}

SendResult SocketCanBus::send(const Frame& frame) {
  if (fd_ < 0) {
    ++counters_.dropped;
    return SendResult::kDropped;
  }
  // Queued frames go first so that the wire sees frames in the order they were sent.
  if (!tx_.empty()) flush();
  if (tx_.empty()) {
    const int err = write_one(frame);
    if (err == 0) {
      ++counters_.sent;
      return SendResult::kSent;
    }
    if (err == EAGAIN || err == EWOULDBLOCK || err == EINTR) {
      ++stats_.eagain;
    } else if (err == ENOBUFS) {
      ++counters_.enobufs;
    } else {
      // ENETDOWN, ENXIO (interface gone), EINVAL (bad length): retrying would not help.
      ++stats_.tx_errors;
      stats_.last_tx_errno = err;
      ++counters_.dropped;
      return SendResult::kDropped;
    }
  }
  if (tx_.push(frame)) {
    ++counters_.queued;
    return SendResult::kQueued;
  }
  ++counters_.dropped;
  return SendResult::kDropped;
}

void SocketCanBus::flush() {
  if (fd_ < 0) return;
  while (!tx_.empty()) {
    const int err = write_one(tx_.front());
    if (err == 0) {
      tx_.pop_front();
      ++counters_.sent;
    } else if (err == EAGAIN || err == EWOULDBLOCK || err == EINTR) {
      ++stats_.eagain;
      return;
    } else if (err == ENOBUFS) {
      ++counters_.enobufs;
      return;
    } else {
      tx_.pop_front();
      ++stats_.tx_errors;
      stats_.last_tx_errno = err;
      ++counters_.dropped;
    }
  }
}

SocketCanBus::Read SocketCanBus::read_one(ReceivedFrame* out) {
  can_frame cf{};
  iovec iov{&cf, sizeof cf};
  alignas(
      cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t)) + 64];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;

  const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n < 0) {
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) ++stats_.rx_errors;
    return Read::kNothing;
  }

  std::int64_t kernel_realtime = 0;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      kernel_realtime = to_ns(ts);
    } else if (c->cmsg_type == SO_RXQ_OVFL) {
      std::uint32_t drops = 0;
      std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
      // The kernel reports a running total per socket (wrapping at 2^32).
      counters_.rx_overflow += static_cast<std::uint32_t>(drops - kernel_drops_);
      kernel_drops_ = drops;
    }
  }

  // The kernel stamps with CLOCK_REALTIME; the project's clock is CLOCK_MONOTONIC. Moving the stamp
  // by the offset between the two keeps the time the frame waited in the socket. It is off only
  // for up to 100 ms after a step of the wall clock, and never later than now.
  const std::int64_t mono_now = clock_ns(CLOCK_MONOTONIC);
  std::int64_t stamp = mono_now;
  if (kernel_realtime != 0) {
    if (!offset_valid_ || mono_now - offset_measured_at_ns_ > 100'000'000) {
      realtime_offset_ns_ = measure_realtime_offset();
      offset_measured_at_ns_ = mono_now;
      offset_valid_ = true;
    }
    stamp = std::min(kernel_realtime - realtime_offset_ns_, mono_now);
  }

  if (n != static_cast<ssize_t>(sizeof cf) || (msg.msg_flags & MSG_TRUNC)) {
    ++stats_.ignored;
    return Read::kSkipped;
  }
  if (cf.can_id & CAN_ERR_FLAG) {
    ++counters_.error_frames;
    if (!events_.push(decode_error_frame(cf.can_id, cf.data, stamp))) ++stats_.events_lost;
    return Read::kEvent;
  }
  if (cf.can_id & CAN_EFF_FLAG) {
    ++stats_.ignored;
    return Read::kSkipped;
  }
  out->frame.id = cf.can_id & CAN_SFF_MASK;
  out->frame.rtr = (cf.can_id & CAN_RTR_FLAG) != 0;
  out->frame.len = std::min<std::uint8_t>(cf.len, CAN_MAX_DLEN);
  out->frame.data = {};
  std::memcpy(out->frame.data.data(), cf.data, out->frame.len);
  out->timestamp_ns = stamp;
  ++counters_.received;
  return Read::kFrame;
}

std::optional<ReceivedFrame> SocketCanBus::receive() {
  if (!stash_.empty()) return stash_.pop();
  if (fd_ < 0) return std::nullopt;
  ReceivedFrame f;
  for (;;) {
    switch (read_one(&f)) {
      case Read::kFrame:
        return f;
      case Read::kEvent:
      case Read::kSkipped:
        continue;
      case Read::kNothing:
        return std::nullopt;
    }
  }
}

std::optional<BusEvent> SocketCanBus::poll_event() {
  if (!events_.empty()) return events_.pop();
  if (fd_ < 0) return std::nullopt;
  // Data frames read on the way are kept for receive(); reading stops when that stash is full, so
  // looking for events never loses a frame.
  ReceivedFrame f;
  while (events_.empty() && !stash_.full()) {
    const Read r = read_one(&f);
    if (r == Read::kNothing) break;
    if (r == Read::kFrame) stash_.push(f);
  }
  return events_.pop();
}

}  // namespace gantry::can
