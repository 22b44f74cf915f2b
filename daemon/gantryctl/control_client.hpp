#pragma once
// gantryctl's end of gantryd's local control socket (--socket PATH): the job protocol's command
// frames out, its reply frames back, framed as protocol/control_message.hpp says. It is a
// can::Bus, so every command of gantryctl runs over it as over SocketCAN.

#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "gantry/can/bus.hpp"
#include "gantry/protocol/control_message.hpp"
#include "gantry/result.hpp"

namespace gantry::cli {

class ControlClient : public can::Bus {
 public:
  // Connects to the socket; replies come back as frames on `reply_id`.
  static Result<std::unique_ptr<ControlClient>> connect(const std::string& path,
                                                        std::uint32_t reply_id);
  ~ControlClient() override;

  can::SendResult send(const can::Frame& frame) override;  // written whole, or kDropped
  void flush() override {}
  std::optional<can::ReceivedFrame> receive() override;
  std::optional<can::BusEvent> poll_event() override { return std::nullopt; }
  can::BusCounters counters() const override { return counters_; }
  int fd() const override { return fd_; }

  // A message of another kind than a command (a trace request), written whole; false if the
  // connection is gone.
  bool send_message(const daemon::protocol::ControlMessage& m);
  // The next message that is not a reply (the trace's), read by receive() or here.
  std::optional<daemon::protocol::ControlMessage> next_message();

  // Why the daemon closed the connection (its error message), once it has.
  const std::optional<std::string>& closed() const { return closed_; }

 private:
  ControlClient(int fd, std::uint32_t reply_id) : fd_(fd), reply_id_(reply_id) {}

  int fd_ = -1;
  std::uint32_t reply_id_;
  bool write_all(const std::vector<std::uint8_t>& bytes);

  daemon::protocol::ControlDecoder in_;
  std::deque<daemon::protocol::ControlMessage> others_;
  can::BusCounters counters_;
  std::optional<std::string> closed_;
};

}  // namespace gantry::cli
