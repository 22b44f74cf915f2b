#include "control_socket.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace gantry::sim {

namespace {

sockaddr_un address(const std::string& path) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), std::min(path.size() + 1, sizeof a.sun_path));
  return a;
}

// Whether a process has a datagram socket bound at `path` (a connect to a left-over file fails).
bool someone_bound(const std::string& path) {
  const int s = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (s < 0) return false;
  const sockaddr_un a = address(path);
  const bool yes = ::connect(s, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
  ::close(s);
  return yes;
}

}  // namespace

std::unique_ptr<ControlSocket> ControlSocket::open(const std::string& path, std::string* error) {
  if (path.empty() || path.size() >= sizeof(sockaddr_un{}.sun_path)) {
    *error = "control socket: the path must have 1..107 characters";
    return nullptr;
  }
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      *error = "control socket " + path + ": exists and is not a socket; it is left alone";
      return nullptr;
    }
    if (someone_bound(path)) {
      *error = "control socket " + path + ": another process uses it (a second gantry-sim?)";
      return nullptr;
    }
    ::unlink(path.c_str());  // left by an earlier run
  }
  std::unique_ptr<ControlSocket> s(new ControlSocket());
  s->fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (s->fd_ < 0) {
    *error = std::string("control socket: ") + std::strerror(errno);
    return nullptr;
  }
  const int on = 1;
  // Every datagram then carries its sender's credentials, checked in receive().
  if (::setsockopt(s->fd_, SOL_SOCKET, SO_PASSCRED, &on, sizeof on) != 0) {
    *error = std::string("control socket: SO_PASSCRED: ") + std::strerror(errno);
    return nullptr;
  }
  const sockaddr_un a = address(path);
  // 0600 from the start: the file is created by bind through the umask (single-threaded here).
  const mode_t old = ::umask(0177);
  const int bound = ::bind(s->fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a);
  const int bind_errno = errno;
  ::umask(old);
  if (bound != 0) {
    *error = "control socket " + path + ": " + std::strerror(bind_errno);
    return nullptr;
  }
  if (::lstat(path.c_str(), &st) == 0) {
    s->dev_ = st.st_dev;
    s->ino_ = st.st_ino;
  }
  s->path_ = path;
  return s;
}

ControlSocket::~ControlSocket() {
  if (fd_ < 0) return;
  ::close(fd_);
  struct stat st {};
  if (!path_.empty() && ::lstat(path_.c_str(), &st) == 0 && S_ISSOCK(st.st_mode) &&
      st.st_dev == dev_ && st.st_ino == ino_) {
    ::unlink(path_.c_str());
  }
}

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
    const ssize_t n = ::recvmsg(fd_, &m, MSG_DONTWAIT);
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
  (void)::sendto(fd_, text.data(), text.size(), MSG_DONTWAIT,
                 reinterpret_cast<const sockaddr*>(&to.from), to.from_len);
}

}  // namespace gantry::sim
