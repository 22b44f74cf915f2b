#pragma once
// A Unix socket bound at a path, for the local control sockets of gantryd and gantry-sim. What
// makes such a file safe to own: it is created with its final mode (bound through a umask, never
// wider for a moment); a path that is not a socket, or a socket another process is bound to, is
// never taken over; a socket nobody is bound to (left by a killed process) is replaced; and at
// the end only this socket is removed, if the path still is it.

#include <sys/types.h>

#include <string>

namespace gantry::unix_socket {

enum class BindFailure {
  kNone,
  kBadPath,     // empty, or longer than sockaddr_un holds (107 characters)
  kNotASocket,  // something else is at the path: left alone
  kInUse,       // a process is bound to the socket at the path
  kNoFolder,    // the folder of the path does not exist
  kSystem,      // socket(), bind() or another call failed: `detail` says how
};

struct SocketFile {
  int fd = -1;
  std::string path;
  dev_t dev = 0;  // the file this object made, to recognise it at the end
  ino_t ino = 0;
};

struct Bound {
  SocketFile file;  // fd >= 0 when bound
  BindFailure failure = BindFailure::kNone;
  std::string detail;  // strerror of the failed call
};

// Binds a new socket of `type` (SOCK_STREAM or SOCK_DGRAM, with SOCK_NONBLOCK / SOCK_CLOEXEC as
// wanted) at `path`, with permission bits `mode` (e.g. 0660). Changes the process's umask for
// the moment of bind(): call it while no other thread creates files.
Bound bind_socket_file(const std::string& path, int type, mode_t mode);

// Closes the socket and removes its file if the path still is that socket.
void close_socket_file(SocketFile& file);

}  // namespace gantry::unix_socket
