#pragma once
// The local control socket: a Unix stream socket through which gantryctl (--socket PATH) sends
// every command, whatever the bus may do ([access], docs/security.md). The file is mode 0660 in
// the control group; every peer is checked when it connects (SO_PEERCRED, SO_PEERGROUPS): root,
// the user gantryd runs as, or a member of the control group. A command gets the same replies as
// on the bus: every reply the daemon sends goes to the bus and to every connected client.
// Messages are framed with a length and a type (protocol/control_message.hpp); a client may also
// ask for the job trace (docs/trace.md), sent in chunks as its socket takes them. Served by the
// housekeeping thread, never blocking.

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gantry/can/frame.hpp"
#include "gantry/protocol/control_message.hpp"
#include "gantry/protocol/trace_message.hpp"
#include "gantry/result.hpp"
#include "gantry/unix_socket/socket_file.hpp"

namespace spdlog {
class logger;
}

namespace gantry::runtime {

class TraceStore;

struct PeerCredentials {
  std::int64_t pid = 0;
  std::uint32_t uid = 0;
  std::uint32_t gid = 0;
  std::vector<std::uint32_t> groups;  // supplementary groups (SO_PEERGROUPS), may be empty
};

// Who may connect: root, `service_uid` (gantryd's own user), or a member of `group` (primary
// or supplementary). The refusal (kBadInput) names the peer and the rule.
Status check_peer(const PeerCredentials& peer, std::uint32_t service_uid, std::uint32_t group,
                  const std::string& group_name);

struct ControlSocketOptions {
  std::string path;
  std::string group = "gantryd";  // the socket's group; the daemon's own group if it has none
  std::uint32_t command_id = 0x680;
  std::uint32_t reply_id = 0x681;
  std::size_t max_clients = 8;
  std::size_t max_pending_bytes = 256 * 1024;  // a client that reads no replies is dropped
  // How often the listening socket is asked for new connections: a syscall per housekeeping
  // pass is a cost under user-mode Linux, and 20 ms is nothing to a person typing a command.
  std::int64_t accept_interval_ns = 20'000'000;
};

class ControlSocket {
 public:
  // Creates the socket at `path`. A socket left by an earlier run is replaced; a socket someone
  // listens on, or anything that is not a socket, is left alone and refused.
  static Result<std::unique_ptr<ControlSocket>> open(const ControlSocketOptions& options,
                                                     std::shared_ptr<spdlog::logger> log);
  ~ControlSocket();
  ControlSocket(const ControlSocket&) = delete;
  ControlSocket& operator=(const ControlSocket&) = delete;

  // Accepts and checks new peers (every accept_interval_ns at most: a pass with nobody
  // connected costs no syscall), reads what the connected ones sent; the next command frame
  // (id = the command id), if any. `now_ns`: the monotonic clock.
  std::optional<can::Frame> receive(std::int64_t now_ns);
  // A reply frame to every client.
  void send(const can::Frame& reply);
  // Writes what the clients' sockets did not take yet, and the next chunks of the traces asked.
  void flush();
  // The job trace a client may fetch (kTraceRequest); `axes` and `period_us` go into every
  // header. Null (the default): a request is answered with an error.
  void set_trace(const TraceStore* store, std::vector<daemon::protocol::TraceAxis> axes,
                 std::uint32_t period_us);

  int clients() const { return static_cast<int>(clients_.size()); }
  std::uint32_t group() const { return gid_; }
  const std::string& path() const { return options_.path; }

 private:
  struct Client {
    int fd = -1;
    PeerCredentials peer;
    daemon::protocol::ControlDecoder in;
    std::vector<std::uint8_t> out;
    bool closing = false;  // close once `out` is written
    // A trace being sent: the store's generation when it was asked, the next row, the rows.
    bool tracing = false;
    std::uint64_t trace_generation = 0;
    std::uint32_t trace_next = 0, trace_rows = 0;
  };

  ControlSocket(ControlSocketOptions options, std::shared_ptr<spdlog::logger> log);
  void accept_new();
  void read_from(Client& c);
  void queue(Client& c, const daemon::protocol::ControlMessage& m);
  void write_to(Client& c);
  void refuse(Client& c, const std::string& why);
  void drop_closed();
  void start_trace(Client& c);
  void send_trace(Client& c);

  ControlSocketOptions options_;
  std::shared_ptr<spdlog::logger> log_;
  unix_socket::SocketFile file_;  // removed at the end only if the path still is this socket
  int fd_ = -1;
  std::uint32_t gid_ = 0;
  std::vector<std::unique_ptr<Client>> clients_;
  std::deque<can::Frame> commands_;
  std::int64_t next_accept_ns_ = 0;
  const TraceStore* trace_ = nullptr;
  std::vector<daemon::protocol::TraceAxis> trace_axes_;
  std::uint32_t trace_period_us_ = 0;
};

}  // namespace gantry::runtime
