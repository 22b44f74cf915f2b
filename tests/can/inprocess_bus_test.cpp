#include "gantry/can/inprocess_bus.hpp"

#include <gtest/gtest.h>
#include <poll.h>

#include <atomic>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"

namespace gantry::can {
namespace {

Frame make_frame(std::uint32_t id, std::uint8_t len = 1, std::uint8_t first = 0) {
  Frame f;
  f.id = id;
  f.len = len;
  for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(first + i);
  return f;
}

TEST(Filter, MasksCompareOnlyTheMaskedBits) {
  EXPECT_TRUE(Filter::exact(0x181).matches(0x181));
  EXPECT_FALSE(Filter::exact(0x181).matches(0x182));
  const Filter tpdo1 = Filter::range(0x180, 0x780);
  EXPECT_TRUE(tpdo1.matches(0x181));
  EXPECT_TRUE(tpdo1.matches(0x1FF));
  EXPECT_FALSE(tpdo1.matches(0x201));
  EXPECT_TRUE(Filter{}.matches(0x123));
  const std::vector<Filter> none;
  EXPECT_TRUE(passes(none, make_frame(0x7FF)));
}

TEST(InProcessBus, DeliversToEveryOtherEndpointButNotTheSender) {
  InProcessNetwork net;
  auto a = net.attach();
  auto b = net.attach();
  auto c = net.attach();
  EXPECT_EQ(net.endpoint_count(), 3u);

  EXPECT_EQ(a->send(make_frame(0x80, 0)), SendResult::kSent);
  EXPECT_FALSE(a->receive().has_value());
  auto rb = b->receive();
  auto rc = c->receive();
  ASSERT_TRUE(rb && rc);
  EXPECT_EQ(rb->frame, make_frame(0x80, 0));
  EXPECT_EQ(rc->frame, make_frame(0x80, 0));
  EXPECT_FALSE(b->receive().has_value());
  EXPECT_EQ(a->counters().sent, 1u);
  EXPECT_EQ(b->counters().received, 1u);
  EXPECT_EQ(net.frames_carried(), 1u);
}

TEST(InProcessBus, ReceiveOwnDeliversToTheSenderToo) {
  InProcessNetwork net;
  InProcessBusOptions o;
  o.receive_own = true;
  auto a = net.attach(o);
  a->send(make_frame(0x123));
  EXPECT_TRUE(a->receive().has_value());
}

TEST(InProcessBus, KeepsOrderAndData) {
  InProcessNetwork net;
  auto a = net.attach();
  auto b = net.attach();
  for (std::uint8_t i = 0; i < 50; ++i) a->send(make_frame(0x200 + i, 8, i));
  for (std::uint8_t i = 0; i < 50; ++i) {
    auto r = b->receive();
    ASSERT_TRUE(r);
    EXPECT_EQ(r->frame, make_frame(0x200 + i, 8, i));
  }
}

TEST(InProcessBus, FiltersPerEndpoint) {
  InProcessNetwork net;
  auto master = net.attach();
  InProcessBusOptions drive_options;
  drive_options.filters = {Filter::exact(0x000), Filter::exact(0x080), Filter::exact(0x201)};
  auto drive = net.attach(drive_options);
  auto sniffer = net.attach();

  master->send(make_frame(0x201, 6));
  master->send(make_frame(0x202, 6));
  master->send(make_frame(0x080, 0));
  ASSERT_EQ(drive->receive()->frame.id, 0x201u);
  ASSERT_EQ(drive->receive()->frame.id, 0x080u);
  EXPECT_FALSE(drive->receive());
  int seen = 0;
  while (sniffer->receive()) ++seen;
  EXPECT_EQ(seen, 3);

  const Filter only_sync[] = {Filter::exact(0x080)};
  drive->set_filters(only_sync);
  master->send(make_frame(0x201, 6));
  EXPECT_FALSE(drive->receive());
}

TEST(InProcessBus, TimestampsComeFromTheManualTime) {
  InProcessNetwork net;
  auto a = net.attach();
  auto b = net.attach();
  net.set_time(1'000);
  a->send(make_frame(1));
  net.set_time(2'500);
  a->send(make_frame(2));
  EXPECT_EQ(b->receive()->timestamp_ns, 1'000);
  EXPECT_EQ(b->receive()->timestamp_ns, 2'500);
  EXPECT_EQ(net.now(), 2'500);
}

TEST(InProcessBus, TimestampsComeFromTheClockCallable) {
  std::int64_t t = 10;
  InProcessNetwork net([&t] { return t += 5; });
  auto a = net.attach();
  auto b = net.attach();
  a->send(make_frame(1));
  a->send(make_frame(2));
  const auto r1 = b->receive();
  const auto r2 = b->receive();
  EXPECT_EQ(r1->timestamp_ns, 15);
  EXPECT_EQ(r2->timestamp_ns, 20);
}

TEST(InProcessBus, BoundedReceiveQueueCountsOverflow) {
  InProcessNetwork net;
  auto a = net.attach();
  InProcessBusOptions small;
  small.rx_capacity = 4;
  auto b = net.attach(small);
  for (int i = 0; i < 10; ++i) a->send(make_frame(0x100 + i));
  EXPECT_EQ(b->counters().rx_overflow, 6u);
  // The oldest frames are the ones kept, as in a socket receive queue.
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b->receive()->frame.id, 0x100u + i);
  EXPECT_FALSE(b->receive());
}

TEST(InProcessBus, HeldMediumQueuesThenDropsThenFlushesInOrder) {
  InProcessNetwork net;
  InProcessBusOptions o;
  o.tx_queue_capacity = 3;
  auto a = net.attach(o);
  auto b = net.attach();

  net.hold(true);
  EXPECT_TRUE(net.held());
  EXPECT_EQ(a->send(make_frame(1)), SendResult::kQueued);
  EXPECT_EQ(a->send(make_frame(2)), SendResult::kQueued);
  EXPECT_EQ(a->send(make_frame(3)), SendResult::kQueued);
  EXPECT_EQ(a->send(make_frame(4)), SendResult::kDropped);
  EXPECT_EQ(a->tx_queue_size(), 3u);
  a->flush();  // still held: nothing moves
  EXPECT_FALSE(b->receive());

  BusCounters c = a->counters();
  EXPECT_EQ(c.queued, 3u);
  EXPECT_EQ(c.dropped, 1u);
  EXPECT_EQ(c.sent, 0u);
  EXPECT_EQ(c.enobufs, 5u);  // four refused sends and one refused flush

  net.hold(false);
  // A new frame must not overtake the queued ones.
  EXPECT_EQ(a->send(make_frame(5)), SendResult::kSent);
  for (std::uint32_t id : {1u, 2u, 3u, 5u}) EXPECT_EQ(b->receive()->frame.id, id);
  EXPECT_EQ(a->tx_queue_size(), 0u);
  EXPECT_EQ(a->counters().sent, 4u);
}

TEST(InProcessBus, FlushAfterReleaseSendsTheQueue) {
  InProcessNetwork net;
  auto a = net.attach();
  auto b = net.attach();
  net.hold(true);
  a->send(make_frame(7));
  net.hold(false);
  EXPECT_FALSE(b->receive());
  a->flush();
  EXPECT_EQ(b->receive()->frame.id, 7u);
}

TEST(InProcessBus, ZeroCapacityQueueDropsImmediately) {
  InProcessNetwork net;
  InProcessBusOptions o;
  o.tx_queue_capacity = 0;
  auto a = net.attach(o);
  net.hold(true);
  EXPECT_EQ(a->send(make_frame(1)), SendResult::kDropped);
  EXPECT_EQ(a->counters().dropped, 1u);
}

TEST(InProcessBus, InjectedEventsReachEveryoneOrOneEndpoint) {
  InProcessNetwork net;
  auto a = net.attach();
  auto b = net.attach();
  net.set_time(42);
  net.inject_event({BusEventKind::kBusOff, 0x40, 0});
  for (auto* bus : {a.get(), b.get()}) {
    auto e = bus->poll_event();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, BusEventKind::kBusOff);
    EXPECT_EQ(e->detail, 0x40u);
    EXPECT_EQ(e->timestamp_ns, 42);
    EXPECT_FALSE(bus->poll_event());
    EXPECT_EQ(bus->counters().error_frames, 1u);
  }
  b->inject_event({BusEventKind::kErrorPassive, 0, 7});
  EXPECT_FALSE(a->poll_event());
  EXPECT_EQ(b->poll_event()->timestamp_ns, 7);
}

TEST(InProcessBus, InjectedFrameReachesEveryEndpoint) {
  InProcessNetwork net;
  auto a = net.attach();
  auto b = net.attach();
  net.inject_frame(make_frame(0x701, 1));
  EXPECT_TRUE(a->receive());
  EXPECT_TRUE(b->receive());
}

TEST(InProcessBus, EndpointsDetachAndOutliveTheNetwork) {
  std::unique_ptr<InProcessBus> a, b;
  {
    InProcessNetwork net;
    a = net.attach();
    b = net.attach();
    { auto c = net.attach(); }
    EXPECT_EQ(net.endpoint_count(), 2u);
  }
  a->send(make_frame(1));
  EXPECT_TRUE(b->receive());
}

TEST(InProcessBus, NotifyFdIsReadableWhileFramesWait) {
  InProcessNetwork net;
  auto a = net.attach();
  InProcessBusOptions o;
  o.notify_fd = true;
  auto b = net.attach(o);
  EXPECT_EQ(a->fd(), -1);
  ASSERT_GE(b->fd(), 0);
  auto readable = [&] {
    pollfd p{b->fd(), POLLIN, 0};
    return ::poll(&p, 1, 0) == 1 && (p.revents & POLLIN);
  };
  EXPECT_FALSE(readable());
  a->send(make_frame(1));
  a->send(make_frame(2));
  EXPECT_TRUE(readable());
  b->receive();
  EXPECT_TRUE(readable());
  b->receive();
  EXPECT_FALSE(readable());
  net.inject_event({BusEventKind::kRestarted, 0, 0});
  EXPECT_TRUE(readable());
  b->poll_event();
  EXPECT_FALSE(readable());
}

TEST(InProcessBus, CyclicCallsDoNotAllocate) {
  std::int64_t t = 0;
  InProcessNetwork net([&t] { return ++t; });
  InProcessBusOptions o;
  o.notify_fd = true;
  o.tx_queue_capacity = 4;
  auto a = net.attach(o);
  auto b = net.attach(o);
  test::start_counting_allocations();
  for (int i = 0; i < 50; ++i) {
    a->send(make_frame(0x180 + i % 4, 8));
    while (b->receive()) {
    }
  }
  net.hold(true);
  for (int i = 0; i < 6; ++i) a->send(make_frame(0x200));  // queued, then dropped
  net.hold(false);
  a->flush();
  net.inject_event({BusEventKind::kErrorWarning, 0, 0});
  while (b->poll_event()) {
  }
  (void)a->counters();
  EXPECT_EQ(test::stop_counting_allocations(), 0);
  EXPECT_EQ(a->counters().dropped, 2u);
}

// A master thread and a drive thread, each owning an endpoint, as the daemon and the simulator do.
TEST(InProcessBus, TwoThreadsExchangeFramesWithoutLoss) {
  InProcessNetwork net;
  InProcessBusOptions big;
  big.rx_capacity = 100000;
  auto master = net.attach(big);
  auto drive = net.attach(big);
  constexpr int kFrames = 20000;
  std::atomic<bool> done{false};
  std::thread drive_thread([&] {
    int got = 0;
    while (got < kFrames) {
      if (auto r = drive->receive()) {
        EXPECT_EQ(get_u32(r->frame.data.data()), static_cast<std::uint32_t>(got));
        Frame reply = make_frame(0x181, 4);
        put_u32(reply.data.data(), static_cast<std::uint32_t>(got));
        drive->send(reply);
        ++got;
      } else {
        std::this_thread::yield();
      }
    }
    done = true;
  });
  int replies = 0;
  for (int i = 0; i < kFrames; ++i) {
    Frame f = make_frame(0x201, 4);
    put_u32(f.data.data(), static_cast<std::uint32_t>(i));
    ASSERT_EQ(master->send(f), SendResult::kSent);
    while (master->receive()) ++replies;
  }
  drive_thread.join();
  while (master->receive()) ++replies;
  EXPECT_TRUE(done);
  EXPECT_EQ(replies, kFrames);
  EXPECT_EQ(master->counters().rx_overflow, 0u);
}

}  // namespace
}  // namespace gantry::can
