#include "gantry/unix_socket/socket_file.hpp"

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace gantry::unix_socket {

namespace {

sockaddr_un address(const std::string& path) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), std::min(path.size() + 1, sizeof a.sun_path));
  return a;
}

// Whether a process is bound to the socket at `path`: connecting to a file nobody is bound to
// fails with ECONNREFUSED (a stream socket must also listen, which gantryd's does from start).
bool someone_bound(const std::string& path, int type) {
  const int s = ::socket(AF_UNIX, (type & 0xF) | SOCK_CLOEXEC, 0);
  if (s < 0) return false;
  const sockaddr_un a = address(path);
  const bool yes = ::connect(s, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
  ::close(s);
  return yes;
}

Bound failed(BindFailure f, int fd = -1, int error = 0) {
  if (fd >= 0) ::close(fd);
  Bound b;
  b.failure = f;
  if (error != 0) b.detail = std::strerror(error);
  return b;
}

}  // namespace

Bound bind_socket_file(const std::string& path, int type, mode_t mode) {
  if (path.empty() || path.size() >= sizeof(sockaddr_un{}.sun_path)) {
    return failed(BindFailure::kBadPath);
  }
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) return failed(BindFailure::kNotASocket);
    if (someone_bound(path, type)) return failed(BindFailure::kInUse);
    ::unlink(path.c_str());  // left by an earlier run that did not end cleanly
  }
  const int fd = ::socket(AF_UNIX, type, 0);
  if (fd < 0) return failed(BindFailure::kSystem, -1, errno);
  const sockaddr_un a = address(path);
  const mode_t old = ::umask(static_cast<mode_t>(~mode & 0777));
  const int bound = ::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
  const int bind_errno = errno;
  ::umask(old);
  if (bound != 0) {
    return failed(bind_errno == ENOENT ? BindFailure::kNoFolder : BindFailure::kSystem, fd,
                  bind_errno);
  }
  // Then exactly `mode`: the file was never wider, and a file system with a umask of its own
  // (hostfs under user-mode Linux applies the host process's) would have left it narrower.
  if (::chmod(path.c_str(), mode) != 0 || ::lstat(path.c_str(), &st) != 0) {
    const int e = errno;
    ::unlink(path.c_str());
    return failed(BindFailure::kSystem, fd, e);
  }
  Bound b;
  b.file = SocketFile{fd, path, st.st_dev, st.st_ino};
  return b;
}

void close_socket_file(SocketFile& f) {
  if (f.fd < 0) return;
  ::close(f.fd);
  f.fd = -1;
  struct stat st {};
  if (::lstat(f.path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode) && st.st_dev == f.dev &&
      st.st_ino == f.ino) {
    ::unlink(f.path.c_str());
  }
}

}  // namespace gantry::unix_socket
