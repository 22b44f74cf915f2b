#include "gantry/can/inprocess_bus.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <mutex>

#include "gantry/can/pi_mutex.hpp"
#include <utility>

#include "gantry/can/fixed_queue.hpp"

namespace gantry::can {

struct InProcessBus::Endpoint {
  Endpoint(const InProcessBusOptions& o)
      : filters(o.filters),
        rx(o.rx_capacity),
        tx(o.tx_queue_capacity),
        events(o.event_capacity),
        receive_own(o.receive_own) {}

  std::vector<Filter> filters;
  FixedQueue<ReceivedFrame> rx;
  FixedQueue<Frame> tx;
  FixedQueue<BusEvent> events;
  bool receive_own;
  BusCounters counters;
  int event_fd = -1;
  bool signalled = false;  // the eventfd holds a non-zero count

  // Both called with the network lock held.
  void wake() {
    if (event_fd >= 0 && !signalled) {
      const std::uint64_t one = 1;
      // A failed write only delays a poll() wake-up; the queues themselves stay correct.
      if (::write(event_fd, &one, sizeof one) == sizeof one) signalled = true;
    }
  }
  void settle() {
    if (event_fd >= 0 && signalled && rx.empty() && events.empty()) {
      std::uint64_t count = 0;
      if (::read(event_fd, &count, sizeof count) == sizeof count) signalled = false;
    }
  }
};

struct InProcessNetwork::State {
  mutable PiMutex mutex;  // priority inheritance: the RT loop shares it with normal threads
  Clock clock;
  std::int64_t manual_time = 0;
  bool held = false;
  std::uint64_t carried = 0;
  std::vector<InProcessBus::Endpoint*> endpoints;

  std::int64_t now() const { return clock ? clock() : manual_time; }

  // Puts one frame on the wire; the lock is held.
  void deliver(const Frame& frame, const InProcessBus::Endpoint* sender) {
    ++carried;
    const ReceivedFrame received{frame, now()};
    for (InProcessBus::Endpoint* ep : endpoints) {
      if (ep == sender && !ep->receive_own) continue;
      if (!passes(ep->filters, frame)) continue;
      if (ep->rx.push(received)) {
        ep->wake();
      } else {
        ++ep->counters.rx_overflow;
      }
    }
  }

  static void queue_event(InProcessBus::Endpoint& ep, const BusEvent& event) {
    // A lost event is counted like a lost frame: the receiver did not keep up.
    if (ep.events.push(event)) {
      ep.wake();
    } else {
      ++ep.counters.rx_overflow;
    }
  }

  // Drains the endpoint's TX queue onto the wire as far as the medium allows; the lock is held.
  void flush(InProcessBus::Endpoint& ep) {
    if (ep.tx.empty()) return;
    if (held) {
      ++ep.counters.enobufs;
      return;
    }
    while (!ep.tx.empty()) {
      deliver(ep.tx.front(), &ep);
      ep.tx.pop_front();
      ++ep.counters.sent;
    }
  }
};

InProcessNetwork::InProcessNetwork() : InProcessNetwork(Clock{}) {}

InProcessNetwork::InProcessNetwork(Clock clock) : state_(std::make_shared<State>()) {
  state_->clock = std::move(clock);
}

InProcessNetwork::~InProcessNetwork() = default;

std::unique_ptr<InProcessBus> InProcessNetwork::attach(InProcessBusOptions options) {
  auto endpoint = std::make_shared<InProcessBus::Endpoint>(options);
  if (options.notify_fd) endpoint->event_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  {
    std::lock_guard lock(state_->mutex);
    state_->endpoints.push_back(endpoint.get());
  }
  return std::unique_ptr<InProcessBus>(
      new InProcessBus(state_, std::move(endpoint), std::move(options.name)));
}

void InProcessNetwork::set_time(std::int64_t ns) {
  std::lock_guard lock(state_->mutex);
  state_->manual_time = ns;
}

std::int64_t InProcessNetwork::now() const {
  std::lock_guard lock(state_->mutex);
  return state_->now();
}

void InProcessNetwork::inject_frame(const Frame& frame) {
  std::lock_guard lock(state_->mutex);
  state_->deliver(frame, nullptr);
}

void InProcessNetwork::inject_event(BusEvent event) {
  std::lock_guard lock(state_->mutex);
  if (event.timestamp_ns == 0) event.timestamp_ns = state_->now();
  for (InProcessBus::Endpoint* ep : state_->endpoints) State::queue_event(*ep, event);
}

void InProcessNetwork::hold(bool held) {
  std::lock_guard lock(state_->mutex);
  state_->held = held;
}

bool InProcessNetwork::held() const {
  std::lock_guard lock(state_->mutex);
  return state_->held;
}

std::size_t InProcessNetwork::endpoint_count() const {
  std::lock_guard lock(state_->mutex);
  return state_->endpoints.size();
}

std::uint64_t InProcessNetwork::frames_carried() const {
  std::lock_guard lock(state_->mutex);
  return state_->carried;
}

InProcessBus::InProcessBus(std::shared_ptr<InProcessNetwork::State> state,
                           std::shared_ptr<Endpoint> endpoint, std::string name)
    : state_(std::move(state)), endpoint_(std::move(endpoint)), name_(std::move(name)) {}

InProcessBus::~InProcessBus() {
  {
    std::lock_guard lock(state_->mutex);
    auto& eps = state_->endpoints;
    eps.erase(std::remove(eps.begin(), eps.end(), endpoint_.get()), eps.end());
  }
  if (endpoint_->event_fd >= 0) ::close(endpoint_->event_fd);
}

SendResult InProcessBus::send(const Frame& frame) {
  std::lock_guard lock(state_->mutex);
  Endpoint& ep = *endpoint_;
  // Frames already queued go first, so the wire sees this endpoint's frames in the order sent.
  state_->flush(ep);
  if (!state_->held && ep.tx.empty()) {
    state_->deliver(frame, &ep);
    ++ep.counters.sent;
    return SendResult::kSent;
  }
  if (state_->held && ep.tx.empty()) ++ep.counters.enobufs;  // flush() counted it otherwise
  if (ep.tx.push(frame)) {
    ++ep.counters.queued;
    return SendResult::kQueued;
  }
  ++ep.counters.dropped;
  return SendResult::kDropped;
}

void InProcessBus::flush() {
  std::lock_guard lock(state_->mutex);
  state_->flush(*endpoint_);
}

std::optional<ReceivedFrame> InProcessBus::receive() {
  std::lock_guard lock(state_->mutex);
  Endpoint& ep = *endpoint_;
  std::optional<ReceivedFrame> f = ep.rx.pop();
  if (f) ++ep.counters.received;
  ep.settle();
  return f;
}

std::optional<BusEvent> InProcessBus::poll_event() {
  std::lock_guard lock(state_->mutex);
  Endpoint& ep = *endpoint_;
  std::optional<BusEvent> e = ep.events.pop();
  if (e) ++ep.counters.error_frames;
  ep.settle();
  return e;
}

BusCounters InProcessBus::counters() const {
  std::lock_guard lock(state_->mutex);
  return endpoint_->counters;
}

int InProcessBus::fd() const { return endpoint_->event_fd; }

void InProcessBus::set_filters(std::span<const Filter> filters) {
  std::lock_guard lock(state_->mutex);
  endpoint_->filters.assign(filters.begin(), filters.end());
}

void InProcessBus::inject_event(BusEvent event) {
  std::lock_guard lock(state_->mutex);
  if (event.timestamp_ns == 0) event.timestamp_ns = state_->now();
  InProcessNetwork::State::queue_event(*endpoint_, event);
}

std::size_t InProcessBus::tx_queue_size() const {
  std::lock_guard lock(state_->mutex);
  return endpoint_->tx.size();
}

}  // namespace gantry::can
