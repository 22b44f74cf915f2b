// SocketCanBus against the kernel's CAN stack on a virtual CAN interface. Runs only where vcan0
// exists and the process may change it (root, or root inside user-mode Linux): the harness
// run_vcan_tests.sh sets that up, natively or in UML. Never run on a host without CAN.
//
// The TX-queue tests put a "plug" qdisc on the interface: it holds frames until released, which is
// how a real controller's full TX queue looks to a socket (vcan itself never pushes back).

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "gantry/socketcan/socketcan_bus.hpp"

namespace gantry::can {
namespace {

std::string vcan() {
  const char* env = std::getenv("GANTRY_VCAN");
  return env != nullptr && *env != '\0' ? env : "vcan0";
}

int sh(const std::string& cmd) {
  const int rc = std::system((cmd + " >/dev/null 2>&1").c_str());
  return rc == -1 ? -1 : WEXITSTATUS(rc);
}

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

Frame make_frame(std::uint32_t id, std::uint8_t len = 2, std::uint8_t first = 0) {
  Frame f;
  f.id = id;
  f.len = len;
  for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(first + 3 * i);
  return f;
}

std::unique_ptr<SocketCanBus> open_or_die(const SocketCanOptions& o = {}) {
  auto r = SocketCanBus::open(vcan(), o);
  if (!r) ADD_FAILURE() << r.error().message;
  return r ? std::move(r).value() : nullptr;
}

// Waits (up to timeout) for a frame, the way a poll loop on fd() would.
std::optional<ReceivedFrame> receive_within(SocketCanBus& bus, int timeout_ms = 1000) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    if (auto f = bus.receive()) return f;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    pollfd p{bus.fd(), POLLIN, 0};
    ::poll(&p, 1, static_cast<int>(left.count()));
  }
}

// A plain CAN_RAW socket for what SocketCanBus deliberately cannot send: error frames (only
// controllers produce them; on vcan a test can forge them) and extended-id frames.
class RawSocket {
 public:
  RawSocket() {
    fd_ = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(if_nametoindex(vcan().c_str()));
    ok_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  }
  ~RawSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool ok() const { return ok_; }
  bool send(canid_t id, std::initializer_list<std::uint8_t> bytes) {
    can_frame cf{};
    cf.can_id = id;
    cf.len = static_cast<std::uint8_t>(bytes.size());
    std::copy(bytes.begin(), bytes.end(), cf.data);
    return ::write(fd_, &cf, sizeof cf) == static_cast<ssize_t>(sizeof cf);
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
};

class Vcan : public ::testing::Test {
 protected:
  void TearDown() override {
    // Tests that plug the interface must not leave it plugged for the next one. Only those pay
    // for the tc call: starting a process costs up to a second inside UML.
    if (plugged_) sh("tc qdisc del dev " + vcan() + " root");
  }
  void plug(int limit_bytes) {
    plugged_ = true;
    ASSERT_EQ(sh("tc qdisc add dev " + vcan() + " root plug limit " + std::to_string(limit_bytes)),
              0)
        << "tc could not add a plug qdisc (sch_plug missing?)";
  }
  void unplug() {
    ASSERT_EQ(sh("tc qdisc change dev " + vcan() + " root plug release_indefinite"), 0);
  }

 private:
  bool plugged_ = false;
};

TEST_F(Vcan, OpensAndCloses) {
  auto bus = open_or_die();
  ASSERT_TRUE(bus);
  EXPECT_TRUE(bus->is_open());
  EXPECT_GE(bus->fd(), 0);
  EXPECT_EQ(bus->interface_name(), vcan());
  EXPECT_EQ(bus->interface_index(), static_cast<int>(if_nametoindex(vcan().c_str())));
  bus->close();
  EXPECT_FALSE(bus->is_open());
  EXPECT_EQ(bus->fd(), -1);
  EXPECT_EQ(bus->send(make_frame(0x123)), SendResult::kDropped);
  EXPECT_FALSE(bus->receive());
  bus->close();  // twice is harmless
}

TEST_F(Vcan, OpenCloseDoesNotLeakDescriptors) {
  int first = -1;
  for (int i = 0; i < 500; ++i) {
    auto bus = open_or_die();
    ASSERT_TRUE(bus);
    if (first < 0) first = bus->fd();
    ASSERT_EQ(bus->fd(), first);  // the lowest free descriptor each time: nothing leaked
  }
}

TEST_F(Vcan, MissingInterfaceIsReported) {
  auto r = SocketCanBus::open("vcan97");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_NE(r.error().message.find("vcan97"), std::string::npos);
  EXPECT_NE(r.error().message.find("ip link add"), std::string::npos) << r.error().message;
}

TEST_F(Vcan, NonCanInterfaceIsRefused) {
  auto r = SocketCanBus::open("lo");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kBadInput) << r.error().message;
  EXPECT_NE(r.error().message.find("'lo' is not a CAN interface"), std::string::npos)
      << r.error().message;
}

TEST_F(Vcan, DownInterfaceIsRefusedUnlessAllowed) {
  ASSERT_EQ(sh("ip link add dev gvcandown type vcan"), 0);
  auto r = SocketCanBus::open("gvcandown");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(r.error().message.find("ip link set up gvcandown"), std::string::npos);
  SocketCanOptions o;
  o.require_up = false;
  auto down = SocketCanBus::open("gvcandown", o);
  ASSERT_TRUE(down) << down.error().message;
  // Sending on a down interface fails at once with ENETDOWN: dropped and counted, never queued.
  EXPECT_EQ(down.value()->send(make_frame(0x1)), SendResult::kDropped);
  EXPECT_EQ(down.value()->stats().last_tx_errno, ENETDOWN);
  EXPECT_EQ(down.value()->tx_queue_size(), 0u);
  down.value().reset();
  EXPECT_EQ(sh("ip link del dev gvcandown"), 0);
}

TEST_F(Vcan, SendAndReceiveBetweenTwoSockets) {
  auto a = open_or_die();
  auto b = open_or_die();
  ASSERT_TRUE(a && b);
  std::vector<Frame> sent;
  for (int i = 0; i < 100; ++i) {
    Frame f = make_frame(static_cast<std::uint32_t>(i * 17 % 0x800),
                         static_cast<std::uint8_t>(i % 9), static_cast<std::uint8_t>(i));
    if (i % 25 == 24) {
      f.rtr = true;
      f.len = 0;
    }
    ASSERT_EQ(a->send(f), SendResult::kSent);
    sent.push_back(f);
  }
  for (const Frame& f : sent) {
    auto r = receive_within(*b);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->frame, f);
    EXPECT_EQ(r->frame.rtr, f.rtr);
  }
  EXPECT_FALSE(b->receive());
  EXPECT_FALSE(a->receive());  // no CAN_RAW_RECV_OWN_MSGS: the sender does not hear itself
  EXPECT_EQ(a->counters().sent, 100u);
  EXPECT_EQ(b->counters().received, 100u);
  EXPECT_EQ(a->counters().dropped + a->counters().queued + a->counters().enobufs, 0u);
}

TEST_F(Vcan, ReceiveOwnAndLoopbackOptions) {
  SocketCanOptions own;
  own.receive_own = true;
  auto a = open_or_die(own);
  auto b = open_or_die();
  a->send(make_frame(0x321));
  EXPECT_TRUE(receive_within(*a));
  EXPECT_TRUE(receive_within(*b));

  SocketCanOptions quiet;
  quiet.loopback = false;  // other sockets on this host no longer see our frames
  auto c = open_or_die(quiet);
  c->send(make_frame(0x322));
  a->send(make_frame(0x323));
  auto r = receive_within(*b);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->frame.id, 0x323u);
}

TEST_F(Vcan, FiltersSelectFramesAndExtendedIdsNeverArrive) {
  auto a = open_or_die();
  SocketCanOptions o;
  o.filters = {Filter::exact(0x181), Filter::range(0x700, 0x780)};
  auto b = open_or_die(o);
  auto all = open_or_die();
  RawSocket raw;
  ASSERT_TRUE(raw.ok());
  for (std::uint32_t id : {0x181u, 0x182u, 0x701u, 0x77Fu, 0x201u, 0x781u}) a->send(make_frame(id));
  ASSERT_TRUE(raw.send(CAN_EFF_FLAG | 0x181, {1, 2}));  // extended 0x181: not ours
  a->send(make_frame(0x77E));
  for (std::uint32_t id : {0x181u, 0x701u, 0x77Fu, 0x77Eu}) {
    auto r = receive_within(*b);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->frame.id, id);
  }
  EXPECT_FALSE(receive_within(*b, 50));
  int n = 0;
  while (receive_within(*all, 50)) ++n;
  EXPECT_EQ(n, 7);  // every standard frame, not the extended one
}

TEST_F(Vcan, TooManyFiltersIsABadOption) {
  SocketCanOptions o;
  o.filters.assign(CAN_RAW_FILTER_MAX + 1, Filter::exact(1));
  auto r = SocketCanBus::open(vcan(), o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kBadInput);
  EXPECT_NE(r.error().message.find("too many receive filters"), std::string::npos)
      << r.error().message;
}

TEST_F(Vcan, TimestampsAreMonotonicAndIncrease) {
  auto a = open_or_die();
  auto b = open_or_die();
  std::vector<std::int64_t> before;
  for (int i = 0; i < 5; ++i) {
    before.push_back(mono_ns());
    a->send(make_frame(0x100 + i));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // Read late on purpose: the stamp must be the arrival time, not the time of this read.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const std::int64_t read_at = mono_ns();
  std::int64_t last = 0;
  for (int i = 0; i < 5; ++i) {
    auto r = b->receive();
    ASSERT_TRUE(r);
    EXPECT_GT(r->timestamp_ns, last);
    // 1 ms of slack for moving the kernel's wall-clock stamp onto the monotonic clock.
    EXPECT_GE(r->timestamp_ns, before[i] - 1'000'000);
    EXPECT_LE(r->timestamp_ns, read_at - 40'000'000) << "stamp looks like the read time";
    if (i > 0) {
      EXPECT_GE(r->timestamp_ns - last, 4'000'000);
    }
    last = r->timestamp_ns;
  }
}

TEST_F(Vcan, FdBecomesReadableWhenAFrameWaits) {
  auto a = open_or_die();
  auto b = open_or_die();
  pollfd p{b->fd(), POLLIN, 0};
  EXPECT_EQ(::poll(&p, 1, 0), 0);
  a->send(make_frame(0x42));
  EXPECT_EQ(::poll(&p, 1, 1000), 1);
  EXPECT_TRUE(b->receive());
  EXPECT_EQ(::poll(&p, 1, 0), 0);
}

TEST_F(Vcan, ErrorFramesAreDecodedAndDoNotDisturbTraffic) {
  auto a = open_or_die();
  auto b = open_or_die();
  SocketCanOptions no_errors;
  no_errors.error_mask = 0;
  auto deaf = open_or_die(no_errors);
  RawSocket raw;
  ASSERT_TRUE(raw.ok());

  a->send(make_frame(0x080, 0));
  ASSERT_TRUE(raw.send(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}));
  a->send(make_frame(0x201, 6));
  ASSERT_TRUE(
      raw.send(CAN_ERR_FLAG | CAN_ERR_CRTL, {0, CAN_ERR_CRTL_TX_PASSIVE, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(raw.send(CAN_ERR_FLAG | CAN_ERR_RESTARTED, {0, 0, 0, 0, 0, 0, 0, 0}));
  a->send(make_frame(0x181, 6));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));

  // Frames first: the error frames in between are set aside for poll_event().
  for (std::uint32_t id : {0x080u, 0x201u, 0x181u}) {
    auto r = b->receive();
    ASSERT_TRUE(r);
    EXPECT_EQ(r->frame.id, id);
  }
  EXPECT_FALSE(b->receive());
  for (BusEventKind k :
       {BusEventKind::kBusOff, BusEventKind::kErrorPassive, BusEventKind::kRestarted}) {
    auto e = b->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, k);
    EXPECT_GT(e->timestamp_ns, 0);
  }
  EXPECT_FALSE(b->poll_event());
  EXPECT_EQ(b->counters().error_frames, 3u);
  EXPECT_EQ(b->counters().received, 3u);

  // A socket without the error subscription sees the traffic only.
  int frames = 0;
  while (deaf->receive()) ++frames;
  EXPECT_EQ(frames, 3);
  EXPECT_FALSE(deaf->poll_event());
  EXPECT_EQ(deaf->counters().error_frames, 0u);
}

TEST_F(Vcan, PollingEventsFirstKeepsTheFramesForReceive) {
  auto a = open_or_die();
  auto b = open_or_die();
  RawSocket raw;
  ASSERT_TRUE(raw.ok());
  a->send(make_frame(0x181));
  a->send(make_frame(0x182));
  ASSERT_TRUE(raw.send(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}));
  a->send(make_frame(0x183));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  auto e = b->poll_event();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, BusEventKind::kBusOff);
  for (std::uint32_t id : {0x181u, 0x182u, 0x183u}) {
    auto r = b->receive();
    ASSERT_TRUE(r);
    EXPECT_EQ(r->frame.id, id);
  }
}

// The kernel's receive queue overflowing (a reader that fell behind) shows in rx_overflow, through
// SO_RXQ_OVFL. The kernel reports the count with the next frame it does queue.
TEST_F(Vcan, ReceiveQueueOverflowIsCounted) {
  auto a = open_or_die();
  SocketCanOptions small;
  small.receive_buffer_bytes = 1;  // the kernel rounds this up to its minimum, a few frames
  auto b = open_or_die(small);
  constexpr int kBurst = 200;
  for (int i = 0; i < kBurst; ++i) ASSERT_EQ(a->send(make_frame(0x300)), SendResult::kSent);
  std::uint64_t got = 0;
  while (b->receive()) ++got;
  a->send(make_frame(0x301));
  ASSERT_TRUE(receive_within(*b));
  ++got;
  EXPECT_LT(got, static_cast<std::uint64_t>(kBurst));
  EXPECT_EQ(got + b->counters().rx_overflow, static_cast<std::uint64_t>(kBurst + 1));
}

// Socket send buffer full (EAGAIN): the bounded user-space queue takes the next frames, drops and
// counts beyond its capacity, and flush() sends the queue in order once the interface drains.
TEST_F(Vcan, UserSpaceQueueTakesOverWhenTheSendBufferIsFull) {
  auto rx = open_or_die();
  SocketCanOptions o;
  o.send_buffer_bytes = 1;  // rounded up to the kernel minimum: a handful of frames in flight
  o.tx_queue_capacity = 8;
  auto tx = open_or_die(o);
  plug(1'000'000);  // holds every frame, drops none

  constexpr int kFrames = 60;
  int sent = 0, queued = 0, dropped = 0;
  for (int i = 0; i < kFrames; ++i) {
    switch (tx->send(make_frame(0x200 + i, 1))) {
      case SendResult::kSent:
        ++sent;
        break;
      case SendResult::kQueued:
        ++queued;
        break;
      case SendResult::kDropped:
        ++dropped;
        break;
    }
  }
  EXPECT_GE(sent, 1);
  EXPECT_EQ(queued, 8);
  EXPECT_EQ(dropped, kFrames - sent - queued);
  EXPECT_GT(dropped, 0);
  EXPECT_GE(tx->stats().eagain, 1u);
  EXPECT_EQ(tx->tx_queue_size(), 8u);
  EXPECT_EQ(tx->counters().queued, 8u);
  EXPECT_EQ(tx->counters().dropped, static_cast<std::uint64_t>(dropped));
  // Frames the socket accepted may already be visible to local sockets: without IFF_ECHO on the
  // interface (vcan's default) the CAN core loops them back before the qdisc. The queued ones
  // cannot.
  std::vector<std::uint32_t> ids;
  while (auto r = receive_within(*rx, 20)) ids.push_back(r->frame.id);
  EXPECT_LE(ids.size(), static_cast<std::size_t>(sent));

  unplug();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (tx->tx_queue_size() > 0 && std::chrono::steady_clock::now() < deadline) {
    pollfd p{tx->fd(), POLLOUT, 0};
    ::poll(&p, 1, 100);
    tx->flush();
  }
  EXPECT_EQ(tx->tx_queue_size(), 0u);
  EXPECT_EQ(tx->counters().sent, static_cast<std::uint64_t>(sent + queued));
  while (auto r = receive_within(*rx, 200)) ids.push_back(r->frame.id);
  ASSERT_EQ(ids.size(), static_cast<std::size_t>(sent + queued));
  for (int i = 0; i < sent + queued; ++i) {
    EXPECT_EQ(ids[i], 0x200u + i) << "frame " << i;  // in order; the dropped ones were the last
  }
}

// Interface TX queue full (the qdisc drops: ENOBUFS, failure mode 7 of CANOPEN.md): counted,
// nothing blocks, and the frames go out after the queue drains.
TEST_F(Vcan, EnobufsIsCountedAndTheFramesFollowLater) {
  auto rx = open_or_die();
  SocketCanOptions o;
  o.tx_queue_capacity = 64;
  auto tx = open_or_die(o);
  plug(10 * static_cast<int>(sizeof(can_frame)));  // room for 10 frames, like txqueuelen 10

  std::vector<SendResult> results;
  for (int i = 0; i < 30; ++i) results.push_back(tx->send(make_frame(0x100 + i, 8)));
  for (int i = 0; i < 10; ++i) EXPECT_EQ(results[i], SendResult::kSent) << i;
  for (int i = 10; i < 30; ++i) EXPECT_EQ(results[i], SendResult::kQueued) << i;
  EXPECT_GE(tx->counters().enobufs, 1u);
  EXPECT_EQ(tx->counters().dropped, 0u);

  unplug();
  for (int tries = 0; tries < 50 && tx->tx_queue_size() > 0; ++tries) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    tx->flush();
  }
  EXPECT_EQ(tx->tx_queue_size(), 0u);
  for (int i = 0; i < 30; ++i) {
    auto r = receive_within(*rx);
    ASSERT_TRUE(r) << "frame " << i;
    EXPECT_EQ(r->frame.id, 0x100u + i);
  }
}

TEST_F(Vcan, DiscardingTheQueueCountsTheLoss) {
  SocketCanOptions o;
  o.tx_queue_capacity = 16;
  auto tx = open_or_die(o);
  plug(2 * static_cast<int>(sizeof(can_frame)));
  for (int i = 0; i < 6; ++i) tx->send(make_frame(0x10));
  EXPECT_EQ(tx->tx_queue_size(), 4u);
  EXPECT_EQ(tx->discard_tx_queue(), 4u);
  EXPECT_EQ(tx->tx_queue_size(), 0u);
  EXPECT_EQ(tx->counters().dropped, 4u);
}

TEST_F(Vcan, SendReceiveFlushAndEventsDoNotAllocate) {
  SocketCanOptions o;
  o.tx_queue_capacity = 16;
  auto tx = open_or_die(o);
  auto rx = open_or_die();
  RawSocket raw;
  ASSERT_TRUE(raw.ok());
  plug(2 * static_cast<int>(sizeof(can_frame)));

  test::start_counting_allocations();
  for (int i = 0; i < 10; ++i) tx->send(make_frame(0x100 + i, 8));  // sent, then queued
  tx->flush();                                                      // refused: still plugged
  EXPECT_EQ(test::stop_counting_allocations(), 0);
  EXPECT_EQ(tx->tx_queue_size(), 8u);

  unplug();
  // Sent after the unplug: the plugged queue would have refused it.
  ASSERT_TRUE(raw.send(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  test::start_counting_allocations();
  tx->flush();
  int frames = 0, events = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while ((frames < 10 || events < 1) && std::chrono::steady_clock::now() < deadline) {
    pollfd p{rx->fd(), POLLIN, 0};
    ::poll(&p, 1, 10);
    if (rx->receive()) ++frames;
    if (rx->poll_event()) ++events;
    (void)rx->counters();
  }
  EXPECT_EQ(test::stop_counting_allocations(), 0);
  EXPECT_EQ(frames, 10);
  EXPECT_EQ(events, 1);
}

TEST_F(Vcan, OversizedFrameIsDroppedNotSent) {
  auto tx = open_or_die();
  Frame f = make_frame(0x1);
  f.len = 9;
  EXPECT_EQ(tx->send(f), SendResult::kDropped);
  EXPECT_EQ(tx->stats().last_tx_errno, EINVAL);
  EXPECT_EQ(tx->counters().sent, 0u);
}

}  // namespace
}  // namespace gantry::can
