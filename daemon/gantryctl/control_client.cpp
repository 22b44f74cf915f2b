#include "control_client.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>

namespace gantry::cli {

namespace proto = daemon::protocol;

Result<std::unique_ptr<ControlClient>> ControlClient::connect(const std::string& path,
                                                              std::uint32_t reply_id) {
  sockaddr_un a{};
  if (path.empty() || path.size() >= sizeof a.sun_path) {
    return Error{ErrorCode::kBadInput, path + ": not a socket path (1..107 characters)"};
  }
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return Error{ErrorCode::kBadInput, std::string("socket: ") + std::strerror(errno)};
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    const int e = errno;
    ::close(fd);
    return Error{ErrorCode::kBadInput,
                 path + ": cannot connect to gantryd (" + std::strerror(e) +
                     (e == EACCES ? "; the socket is for root, gantryd and its group" : "") + ")"};
  }
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  return std::unique_ptr<ControlClient>(new ControlClient(fd, reply_id));
}

ControlClient::~ControlClient() {
  if (fd_ >= 0) ::close(fd_);
}

can::SendResult ControlClient::send(const can::Frame& frame) {
  if (!write_all(
          proto::encode_control(proto::frame_message(proto::ControlType::kCommand, frame)))) {
    ++counters_.dropped;
    return can::SendResult::kDropped;
  }
  ++counters_.sent;
  return can::SendResult::kSent;
}

bool ControlClient::send_message(const proto::ControlMessage& m) {
  return write_all(proto::encode_control(m));
}

std::optional<proto::ControlMessage> ControlClient::next_message() {
  if (others_.empty()) {
    // Reading is receive()'s: the replies it reads meanwhile are not this caller's business.
    while (receive()) {
    }
  }
  if (others_.empty()) return std::nullopt;
  proto::ControlMessage m = std::move(others_.front());
  others_.pop_front();
  return m;
}

bool ControlClient::write_all(const std::vector<std::uint8_t>& bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
      pollfd p{fd_, POLLOUT, 0};
      if (::poll(&p, 1, 1000) > 0) continue;  // the daemon reads every pass: it will take it
    }
    return false;
  }
  return true;
}

std::optional<can::ReceivedFrame> ControlClient::receive() {
  for (;;) {
    while (auto m = in_.next()) {
      if (m->type == proto::ControlType::kError) {
        closed_ = std::string(m->payload.begin(), m->payload.end());
        continue;
      }
      if (m->type != proto::ControlType::kReply) {
        others_.push_back(std::move(*m));  // a trace's, for next_message()
        continue;
      }
      if (auto f = proto::message_frame(*m, reply_id_)) {
        ++counters_.received;
        return can::ReceivedFrame{*f, 0};
      }
    }
    if (!in_.status()) {
      if (!closed_) closed_ = in_.status().message();
      return std::nullopt;
    }
    std::array<std::uint8_t, 4096> buf{};
    const ssize_t n = ::recv(fd_, buf.data(), buf.size(), MSG_DONTWAIT);
    if (n > 0) {
      in_.feed(buf.data(), static_cast<std::size_t>(n));
      continue;
    }
    if (n == 0 && !closed_) closed_ = "gantryd closed the connection";
    return std::nullopt;
  }
}

}  // namespace gantry::cli
