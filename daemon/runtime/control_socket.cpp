#include "runtime/control_socket.hpp"

#include <fcntl.h>
#include <grp.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>

namespace gantry::runtime {

namespace proto = daemon::protocol;

namespace {

Error failure(const std::string& path, const std::string& what) {
  return Error{ErrorCode::kBadInput, "control socket " + path + ": " + what};
}

sockaddr_un address(const std::string& path) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), std::min(path.size() + 1, sizeof a.sun_path));
  return a;
}

// Whether a process listens on the socket file at `path` (connect succeeds).
bool someone_listens(const std::string& path) {
  const int s = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (s < 0) return false;
  const sockaddr_un a = address(path);
  const bool yes = ::connect(s, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
  ::close(s);
  return yes;
}

std::optional<std::uint32_t> group_id(const std::string& name) {
  group g{};
  group* found = nullptr;
  std::array<char, 4096> buf{};
  if (::getgrnam_r(name.c_str(), &g, buf.data(), buf.size(), &found) == 0 && found) {
    return static_cast<std::uint32_t>(found->gr_gid);
  }
  return std::nullopt;
}

PeerCredentials credentials(int fd) {
  PeerCredentials p;
  ucred c{};
  socklen_t n = sizeof c;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &c, &n) == 0) {
    p.pid = c.pid;
    p.uid = c.uid;
    p.gid = c.gid;
  } else {
    p.uid = p.gid = 0xFFFFFFFFu;  // unknown: refused below (no such user or group)
  }
  std::array<gid_t, 256> groups{};
  socklen_t len = sizeof groups;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &len) == 0) {
    p.groups.assign(groups.begin(), groups.begin() + len / sizeof(gid_t));
  }
  return p;
}

}  // namespace

std::optional<std::string> check_peer(const PeerCredentials& p, std::uint32_t service_uid,
                                      std::uint32_t group, const std::string& group_name) {
  if (p.uid == 0 || p.uid == service_uid || p.gid == group) return std::nullopt;
  if (std::find(p.groups.begin(), p.groups.end(), group) != p.groups.end()) return std::nullopt;
  return "refused: process " + std::to_string(p.pid) + " (uid " + std::to_string(p.uid) + ", gid " +
         std::to_string(p.gid) + ") is not root, not gantryd's user (uid " +
         std::to_string(service_uid) + ") and not in group " + group_name + " (gid " +
         std::to_string(group) + ")";
}

ControlSocket::ControlSocket(ControlSocketOptions options, std::shared_ptr<spdlog::logger> log)
    : options_(std::move(options)), log_(std::move(log)) {}

ControlSocket::~ControlSocket() {
  for (auto& c : clients_) ::close(c->fd);
  if (fd_ < 0) return;
  ::close(fd_);
  // Only the socket this object made: never a file that has taken its place since.
  struct stat st {};
  if (::lstat(options_.path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode) && st.st_dev == dev_ &&
      st.st_ino == ino_) {
    ::unlink(options_.path.c_str());
  }
}

Result<std::unique_ptr<ControlSocket>> ControlSocket::open(const ControlSocketOptions& o,
                                                           std::shared_ptr<spdlog::logger> log) {
  if (o.path.empty() || o.path.size() >= sizeof(sockaddr_un{}.sun_path)) {
    return failure(o.path, "the path must have 1..107 characters");
  }
  struct stat st {};
  if (::lstat(o.path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      return failure(o.path,
                     "exists and is not a socket; it is left alone (remove it, or set "
                     "[access] control_socket to another path)");
    }
    if (someone_listens(o.path)) {
      return failure(o.path, "another process listens on it (a second gantryd?)");
    }
    ::unlink(o.path.c_str());  // left by an earlier run that did not end cleanly
  }
  std::unique_ptr<ControlSocket> s(new ControlSocket(o, std::move(log)));
  s->fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (s->fd_ < 0) return failure(o.path, std::strerror(errno));
  const sockaddr_un a = address(o.path);
  // The file is created by bind with the umask applied: 0660 from the start, never wider. This
  // runs before any thread of the daemon exists, so the process-wide umask is ours for a moment.
  const mode_t old = ::umask(0117);
  const int bound = ::bind(s->fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a);
  const int bind_errno = errno;
  ::umask(old);
  if (bound != 0) {
    if (bind_errno == ENOENT) {
      return failure(o.path,
                     "its folder does not exist (the unit's RuntimeDirectory=gantryd makes "
                     "/run/gantryd; without systemd create the folder, or set [access] "
                     "control_socket = \"\")");
    }
    return failure(o.path, std::strerror(bind_errno));
  }
  if (::lstat(o.path.c_str(), &st) != 0) return failure(o.path, std::strerror(errno));
  s->dev_ = st.st_dev;
  s->ino_ = st.st_ino;
  s->gid_ = static_cast<std::uint32_t>(::getegid());
  if (auto g = group_id(o.group)) {
    // Root may give the file any group, a member its own groups; else it keeps ours.
    if (*g != s->gid_ && ::chown(o.path.c_str(), static_cast<uid_t>(-1), *g) != 0) {
      return failure(o.path, "cannot give it to group " + o.group + ": " + std::strerror(errno));
    }
    s->gid_ = *g;
  } else if (s->log_) {
    s->log_->warn("control socket {}: no group {}; it belongs to gantryd's own group (gid {})",
                  o.path, o.group, s->gid_);
  }
  if (::listen(s->fd_, 8) != 0) return failure(o.path, std::strerror(errno));
  if (s->log_) s->log_->info("control socket {} (mode 0660, gid {})", o.path, s->gid_);
  return s;
}

void ControlSocket::accept_new() {
  for (;;) {
    const int fd = ::accept4(fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN: nobody waiting (or an error the next pass retries)
    auto c = std::make_unique<Client>();
    c->fd = fd;
    c->peer = credentials(fd);
    const std::string group_name = options_.group;
    if (auto why = check_peer(c->peer, static_cast<std::uint32_t>(::geteuid()), gid_, group_name)) {
      if (log_) log_->warn("control socket: {}", *why);
      refuse(*c, *why);
    } else if (clients_.size() >= options_.max_clients) {
      refuse(*c, "refused: " + std::to_string(options_.max_clients) + " clients are connected");
    } else if (log_) {
      log_->info("control socket: client connected (pid {}, uid {})", c->peer.pid, c->peer.uid);
    }
    write_to(*c);
    clients_.push_back(std::move(c));
  }
}

void ControlSocket::refuse(Client& c, const std::string& why) {
  queue(c, proto::ControlMessage{proto::ControlType::kError,
                                 std::vector<std::uint8_t>(why.begin(), why.end())});
  c.closing = true;
}

void ControlSocket::queue(Client& c, const proto::ControlMessage& m) {
  const auto bytes = proto::encode_control(m);
  if (c.out.size() + bytes.size() > options_.max_pending_bytes) {
    // It reads nothing: it must not hold the daemon's memory, nor slow the others down.
    if (log_ && !c.closing)
      log_->warn("control socket: client (pid {}) reads no replies: dropped", c.peer.pid);
    c.out.clear();
    c.closing = true;
    ::shutdown(c.fd, SHUT_RDWR);
    return;
  }
  c.out.insert(c.out.end(), bytes.begin(), bytes.end());
}

void ControlSocket::write_to(Client& c) {
  while (!c.out.empty()) {
    const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n <= 0) {
      if (n < 0 && (errno == EAGAIN || errno == EINTR)) return;
      c.out.clear();
      c.closing = true;  // the peer went away
      return;
    }
    c.out.erase(c.out.begin(), c.out.begin() + n);
  }
}

void ControlSocket::read_from(Client& c) {
  std::array<std::uint8_t, 4096> buf{};
  for (;;) {
    const ssize_t n = ::recv(c.fd, buf.data(), buf.size(), MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
      c.closing = true;  // closed by the peer
      c.out.clear();
      return;
    }
    if (n < 0) break;
    c.in.feed(buf.data(), static_cast<std::size_t>(n));
    while (auto m = c.in.next()) {
      if (m->type != proto::ControlType::kCommand) {
        const std::string text =
            "unsupported message type " + std::to_string(static_cast<int>(m->type));
        queue(c, proto::ControlMessage{proto::ControlType::kError,
                                       std::vector<std::uint8_t>(text.begin(), text.end())});
        c.closing = true;
        return;
      }
      auto f = proto::message_frame(*m, options_.command_id);
      if (!f) {
        refuse(c, "a command carries at most 8 bytes, got " + std::to_string(m->payload.size()));
        return;
      }
      commands_.push_back(*f);
    }
    if (c.in.error()) {
      refuse(c, *c.in.error());
      return;
    }
  }
}

void ControlSocket::drop_closed() {
  std::erase_if(clients_, [](const std::unique_ptr<Client>& c) {
    if (!c->closing || !c->out.empty()) return false;
    ::close(c->fd);
    return true;
  });
}

std::optional<can::Frame> ControlSocket::receive(std::int64_t now_ns) {
  if (commands_.empty()) {
    if (now_ns >= next_accept_ns_) {
      next_accept_ns_ = now_ns + options_.accept_interval_ns;
      accept_new();
    }
    for (auto& c : clients_) {
      if (!c->closing) read_from(*c);
      write_to(*c);
    }
    drop_closed();
  }
  if (commands_.empty()) return std::nullopt;
  const can::Frame f = commands_.front();
  commands_.pop_front();
  return f;
}

void ControlSocket::send(const can::Frame& reply) {
  const auto m = proto::frame_message(proto::ControlType::kReply, reply);
  for (auto& c : clients_) {
    if (!c->closing) queue(*c, m);
  }
}

void ControlSocket::flush() {
  for (auto& c : clients_) write_to(*c);
  drop_closed();
}

}  // namespace gantry::runtime
