#pragma once
// An in-process CAN medium: a network object stands for the wire (and the kernel), endpoints
// attached to it implement can::Bus. A frame sent by one endpoint reaches every other endpoint
// whose filters accept it, never the sender itself (SocketCAN's default without
// CAN_RAW_RECV_OWN_MSGS). Tests, the simulator and demo runs use it to put the CANopen master and
// simulated drives in one process with a controlled clock.
//
// Locking: one mutex per network guards every endpoint's queues. That is fine here because the
// network stands in for the kernel, and a daemon thread and a simulator thread can each own an
// endpoint; it is not what the real-time path runs on hardware, which is SocketCanBus
// (drivers/socketcan), where the kernel does the sharing. After construction no call allocates.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gantry/can/bus.hpp"
#include "gantry/can/filter.hpp"
#include "gantry/can/frame.hpp"

namespace gantry::can {

struct InProcessBusOptions {
  std::string name = "inproc";         // shows up in logs only
  std::vector<Filter> filters;         // empty: receive every frame
  std::size_t rx_capacity = 256;       // frames waiting to be received; beyond that they are lost
  std::size_t tx_queue_capacity = 64;  // frames kept while the medium is held (see hold())
  std::size_t event_capacity = 32;     // bus events waiting in poll_event()
  bool receive_own = false;            // also deliver this endpoint's own frames to itself
  // Give the endpoint an eventfd that is readable while frames or events wait, so a poll loop can
  // wait on it as it would on a CAN socket. Off by default: it costs two syscalls per wake-up.
  bool notify_fd = false;
};

class InProcessBus;

class InProcessNetwork {
 public:
  // Returns the current time in nanoseconds; called under the network lock, so it must not call
  // back into the network.
  using Clock = std::function<std::int64_t()>;

  // Without a clock the network keeps a manual time, advanced with set_time().
  InProcessNetwork();
  explicit InProcessNetwork(Clock clock);
  ~InProcessNetwork();
  InProcessNetwork(const InProcessNetwork&) = delete;
  InProcessNetwork& operator=(const InProcessNetwork&) = delete;

  // Attaches a new endpoint. The medium lives as long as the network or any endpoint does, so the
  // order of destruction does not matter.
  std::unique_ptr<InProcessBus> attach(InProcessBusOptions options = {});

  // Manual time (ignored when a clock was given).
  void set_time(std::int64_t ns);
  std::int64_t now() const;

  // Delivers a frame to every endpoint as if a node outside the process had sent it.
  void inject_frame(const Frame& frame);
  // Delivers a bus event to every endpoint (a bus-off is seen by everyone on the wire). A timestamp
  // of 0 is replaced by now().
  void inject_event(BusEvent event);

  // While held, the medium accepts no frames: sends go to each sender's bounded queue (counted as
  // enobufs, as the kernel's full TX queue would be) until release and flush(). Models a saturated
  // bus or a controller in bus-off.
  void hold(bool held);
  bool held() const;

  std::size_t endpoint_count() const;
  // Frames the medium carried (each sent frame counts once, whatever the number of receivers).
  std::uint64_t frames_carried() const;

  struct State;  // shared with the endpoints; defined in the .cpp

 private:
  std::shared_ptr<State> state_;
};

class InProcessBus final : public Bus {
 public:
  ~InProcessBus() override;
  InProcessBus(const InProcessBus&) = delete;
  InProcessBus& operator=(const InProcessBus&) = delete;

  SendResult send(const Frame& frame) override;
  void flush() override;
  std::optional<ReceivedFrame> receive() override;
  std::optional<BusEvent> poll_event() override;
  BusCounters counters() const override;
  // The eventfd when InProcessBusOptions::notify_fd is set, else -1.
  int fd() const override;

  // Replaces the receive filters (may allocate; not for the cyclic path).
  void set_filters(std::span<const Filter> filters);
  // Queues a bus event for this endpoint only (e.g. a controller problem seen by one node).
  void inject_event(BusEvent event);
  // Frames waiting in this endpoint's user-space TX queue.
  std::size_t tx_queue_size() const;
  const std::string& name() const { return name_; }

  struct Endpoint;  // this endpoint's queues; defined in the .cpp

 private:
  friend class InProcessNetwork;
  InProcessBus(std::shared_ptr<InProcessNetwork::State> state, std::shared_ptr<Endpoint> endpoint,
               std::string name);

  std::shared_ptr<InProcessNetwork::State> state_;
  std::shared_ptr<Endpoint> endpoint_;
  std::string name_;
};

}  // namespace gantry::can
