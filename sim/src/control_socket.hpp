#pragma once
// gantry-sim's control socket (--control PATH): a Unix datagram socket for fault injection
// commands. It can make drives fall silent or fault, so it is the simulator user's alone: the
// file is mode 0600 from the moment it exists, and every datagram's sender is checked
// (SCM_CREDENTIALS): root or the user the simulator runs as. Only a socket is ever removed:
// a left-over socket at start (nobody bound to it), and at the end the socket this object made,
// if the path still is that socket.

#include <sys/socket.h>
#include <sys/types.h>
#include <sys/un.h>

#include <memory>
#include <optional>
#include <string>

#include "gantry/result.hpp"
#include "gantry/unix_socket/socket_file.hpp"

namespace gantry::sim {

class ControlSocket {
 public:
  // kBadInput for a path a socket cannot have, kUnavailable for a path in use or not a socket,
  // kNotFound for a missing folder, kSystem for what else the kernel refuses.
  static Result<std::unique_ptr<ControlSocket>> open(const std::string& path);
  ~ControlSocket();
  ControlSocket(const ControlSocket&) = delete;
  ControlSocket& operator=(const ControlSocket&) = delete;

  struct Datagram {
    std::string text;
    sockaddr_un from{};
    socklen_t from_len = 0;  // sizeof(sa_family_t) or less: an unbound sender, no reply
  };
  // The next datagram from a permitted sender. A refused sender is answered "error: refused:
  // ..." (when it can be answered) and `refusal` says why, for the log.
  std::optional<Datagram> receive(std::string* refusal);
  void reply(const Datagram& to, const std::string& text);

  int fd() const { return file_.fd; }

 private:
  ControlSocket() = default;
  unix_socket::SocketFile file_;
};

}  // namespace gantry::sim
