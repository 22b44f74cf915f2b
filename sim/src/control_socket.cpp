#include "control_socket.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "gantry/unix_socket/socket_file.hpp"

namespace gantry::sim {

Result<std::unique_ptr<ControlSocket>> ControlSocket::open(const std::string& path) {
  // 0600 from the start: bound through a umask (the simulator is single-threaded here).
  auto bound = unix_socket::bind_socket_file(path, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0600);
  using F = unix_socket::BindFailure;
  const std::string where = "control socket " + path + ": ";
  switch (bound.failure) {
    case F::kNone:
      break;
    case F::kBadPath:
      return Error{ErrorCode::kBadInput, "control socket: the path must have 1..107 characters"};
    case F::kNotASocket:
      return Error{ErrorCode::kUnavailable, where + "exists and is not a socket; it is left alone"};
    case F::kInUse:
      return Error{ErrorCode::kUnavailable,
                   where + "another process uses it (a second gantry-sim?)"};
    case F::kNoFolder:
      return Error{ErrorCode::kNotFound, where + "its folder does not exist"};
    case F::kSystem:
      return Error{ErrorCode::kSystem, where + bound.detail};
  }
  std::unique_ptr<ControlSocket> s(new ControlSocket());
  s->file_ = bound.file;
  const int on = 1;
  // Every datagram then carries its sender's credentials, checked in receive().
  if (::setsockopt(s->file_.fd, SOL_SOCKET, SO_PASSCRED, &on, sizeof on) != 0) {
    return Error{ErrorCode::kSystem, where + "SO_PASSCRED: " + std::strerror(errno)};
  }
  return s;
}

ControlSocket::~ControlSocket() { unix_socket::close_socket_file(file_); }

std::optional<ControlSocket::Datagram> ControlSocket::receive(std::string* refusal) {
  for (;;) {
    Datagram d;
    char buf[512];
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(ucred))];
    iovec iov{buf, sizeof buf - 1};
    msghdr m{};
    m.msg_name = &d.from;
    m.msg_namelen = sizeof d.from;
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = control;
    m.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(file_.fd, &m, MSG_DONTWAIT);
    if (n < 0) return std::nullopt;
    d.from_len = m.msg_namelen;
    const ucred* who = nullptr;
    for (cmsghdr* c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_CREDENTIALS) {
        who = reinterpret_cast<const ucred*>(CMSG_DATA(c));
      }
    }
    const uid_t me = ::geteuid();
    if (who && (who->uid == 0 || who->uid == me)) {
      d.text.assign(buf, static_cast<std::size_t>(n));
      return d;
    }
    const std::string why = who ? "refused: uid " + std::to_string(who->uid) +
                                      " is not root or gantry-sim's user (uid " +
                                      std::to_string(me) + ")"
                                : std::string("refused: no sender credentials");
    if (refusal) *refusal = why;
    reply(d, "error: " + why);
  }
}

void ControlSocket::reply(const Datagram& to, const std::string& text) {
  // Only a bound sender has an address to answer to.
  if (to.from_len <= sizeof(sa_family_t)) return;
  (void)::sendto(file_.fd, text.data(), text.size(), MSG_DONTWAIT,
                 reinterpret_cast<const sockaddr*>(&to.from), to.from_len);
}

}  // namespace gantry::sim
