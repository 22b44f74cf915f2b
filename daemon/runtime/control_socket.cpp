#include "gantry/runtime/control_socket.hpp"

#include <fcntl.h>
#include <grp.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>

#include "gantry/runtime/trace_store.hpp"
#include "gantry/unix_socket/socket_file.hpp"

namespace gantry::runtime {

namespace proto = daemon::protocol;

namespace {

// A trace goes out in chunks of this many rows (about 35 kB for three axes), and only while
// the client has less than kTraceBacklog bytes waiting: far below max_pending_bytes, so a client
// that fetches a long trace is never taken for one that reads nothing. Each chunk is handed to
// the socket at once, so a pass sends what the socket's buffer takes, up to kTraceChunksPerPass
// chunks (a bounded copy: the housekeeping pass stays short).
constexpr std::uint32_t kTraceChunkRows = 256;
constexpr std::size_t kTraceBacklog = 64 * 1024;
constexpr int kTraceChunksPerPass = 16;

Error failure(const std::string& path, const std::string& what) {
  return Error{ErrorCode::kBadInput, "control socket " + path + ": " + what};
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

Status check_peer(const PeerCredentials& p, std::uint32_t service_uid, std::uint32_t group,
                  const std::string& group_name) {
  if (p.uid == 0 || p.uid == service_uid || p.gid == group) return Status::ok();
  if (std::find(p.groups.begin(), p.groups.end(), group) != p.groups.end()) return Status::ok();
  return {ErrorCode::kBadInput, "refused: process " + std::to_string(p.pid) + " (uid " +
                                    std::to_string(p.uid) + ", gid " + std::to_string(p.gid) +
                                    ") is not root, not gantryd's user (uid " +
                                    std::to_string(service_uid) + ") and not in group " +
                                    group_name + " (gid " + std::to_string(group) + ")"};
}

ControlSocket::ControlSocket(ControlSocketOptions options, std::shared_ptr<spdlog::logger> log)
    : options_(std::move(options)), log_(std::move(log)) {}

ControlSocket::~ControlSocket() {
  for (auto& c : clients_) ::close(c->fd);
  unix_socket::close_socket_file(file_);
}

Result<std::unique_ptr<ControlSocket>> ControlSocket::open(const ControlSocketOptions& o,
                                                           std::shared_ptr<spdlog::logger> log) {
  // Mode 0660 from the start. This runs before any thread of the daemon exists, so the
  // process-wide umask the bind goes through is ours for that moment.
  auto bound =
      unix_socket::bind_socket_file(o.path, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0660);
  using F = unix_socket::BindFailure;
  switch (bound.failure) {
    case F::kNone:
      break;
    case F::kBadPath:
      return failure(o.path, "the path must have 1..107 characters");
    case F::kNotASocket:
      return failure(o.path,
                     "exists and is not a socket; it is left alone (remove it, or set "
                     "[access] control_socket to another path)");
    case F::kInUse:
      return failure(o.path, "another process listens on it (a second gantryd?)");
    case F::kNoFolder:
      return failure(o.path,
                     "its folder does not exist (the unit's RuntimeDirectory=gantryd makes "
                     "/run/gantryd; without systemd create the folder, or set [access] "
                     "control_socket = \"\")");
    case F::kSystem:
      return failure(o.path, bound.detail);
  }
  std::unique_ptr<ControlSocket> s(new ControlSocket(o, std::move(log)));
  s->file_ = bound.file;
  s->fd_ = bound.file.fd;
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
    if (const Status may =
            check_peer(c->peer, static_cast<std::uint32_t>(::geteuid()), gid_, group_name);
        !may) {
      if (log_) log_->warn("control socket: {}", may.message());
      refuse(*c, may.message());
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
      if (m->type == proto::ControlType::kTraceRequest) {
        start_trace(c);
        if (c.closing) return;
        continue;
      }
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
    if (!c.in.status()) {
      refuse(c, c.in.status().message());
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
  for (auto& c : clients_) {
    if (c->tracing && !c->closing) send_trace(*c);
    write_to(*c);
  }
  drop_closed();
}

void ControlSocket::set_trace(const TraceStore* store, std::vector<proto::TraceAxis> axes,
                              std::uint32_t period_us) {
  trace_ = store;
  trace_axes_ = std::move(axes);
  trace_period_us_ = period_us;
}

void ControlSocket::start_trace(Client& c) {
  if (!trace_ || trace_->capacity() == 0) {
    refuse(c, "no trace: gantryd keeps none ([trace] cycles = 0)");
    return;
  }
  if (c.tracing) {
    refuse(c, "a trace is being sent on this connection already");
    return;
  }
  proto::TraceHeader h;
  h.period_us = trace_period_us_;
  h.job_id = trace_->job_id();
  h.rows = static_cast<std::uint32_t>(trace_->rows().size());
  h.capacity = static_cast<std::uint32_t>(trace_->capacity());
  h.dropped = static_cast<std::uint32_t>(std::min<std::uint64_t>(trace_->dropped(), UINT32_MAX));
  h.lost = static_cast<std::uint32_t>(std::min<std::uint64_t>(trace_->lost(), UINT32_MAX));
  h.complete = !trace_->recording();
  h.axes = trace_axes_;
  queue(c, proto::ControlMessage{proto::ControlType::kTraceHeader, proto::encode_trace_header(h)});
  c.tracing = true;
  c.trace_generation = trace_->generation();
  c.trace_next = 0;
  c.trace_rows = h.rows;
  if (log_) {
    log_->info("control socket: sending the trace of job {} ({} cycles) to pid {}", h.job_id,
               h.rows, c.peer.pid);
  }
}

void ControlSocket::send_trace(Client& c) {
  const int axes = static_cast<int>(trace_axes_.size());
  for (int chunks = 0;
       c.tracing && !c.closing && c.out.size() < kTraceBacklog && chunks < kTraceChunksPerPass;
       ++chunks) {
    if (trace_->generation() != c.trace_generation) {
      c.tracing = false;
      refuse(c, "a new job started while its trace was being sent: the trace is gone, fetch again");
      return;
    }
    if (c.trace_next == c.trace_rows) {
      queue(c, proto::ControlMessage{proto::ControlType::kTraceEnd,
                                     proto::encode_trace_end(c.trace_rows)});
      c.tracing = false;
      return;
    }
    const std::uint32_t n = std::min(kTraceChunkRows, c.trace_rows - c.trace_next);
    const auto rows = trace_->rows().subspan(c.trace_next, n);
    queue(c, proto::ControlMessage{proto::ControlType::kTraceRows,
                                   proto::encode_trace_rows(c.trace_next, rows, axes)});
    c.trace_next += n;
    write_to(c);
  }
}

}  // namespace gantry::runtime
