#include "gantry/config/file_permissions.hpp"

#include <fcntl.h>
#include <pwd.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace gantry::daemon::config {

namespace {

std::string user_name(std::uint32_t uid) {
  // getpwuid_r with a fixed buffer: the name is for the message only.
  passwd pw{};
  passwd* found = nullptr;
  std::array<char, 1024> buf{};
  if (::getpwuid_r(uid, &pw, buf.data(), buf.size(), &found) == 0 && found) {
    return std::to_string(uid) + " (" + found->pw_name + ")";
  }
  return std::to_string(uid);
}

Error refusal(std::string message) { return Error{ErrorCode::kBadInput, std::move(message)}; }

}  // namespace

Status check_config_permissions(std::uint32_t mode, const std::string& path, const char* what) {
  constexpr std::uint32_t kGroupWrite = 0020;
  constexpr std::uint32_t kOtherWrite = 0002;
  if ((mode & (kGroupWrite | kOtherWrite)) == 0) return Status::ok();
  char perms[8];
  std::snprintf(perms, sizeof perms, "%04o", static_cast<unsigned>(mode & 07777));
  return refusal(path + ": mode " + perms + " lets " +
                 ((mode & kGroupWrite) && (mode & kOtherWrite) ? "group and others"
                  : (mode & kGroupWrite)                       ? "the group"
                                                               : "others") +
                 " write " + what + "; refusing it (fix with: chmod go-w " + path + ")");
}

Status check_trusted_file(const FileFacts& f, const std::string& path, std::uint32_t service_uid,
                          const char* what) {
  if (!S_ISREG(f.mode)) return refusal(path + ": is not a regular file");
  if (f.owner != 0 && f.owner != service_uid) {
    return refusal(path + ": owned by uid " + user_name(f.owner) +
                   ", not by root or the user gantryd runs as (uid " + user_name(service_uid) +
                   "), who alone may change " + what + "; refusing it (fix with: chown root " +
                   path + ")");
  }
  return check_config_permissions(f.mode, path, what);
}

Result<std::string> read_trusted_file(const std::string& path, const char* what) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    const int e = errno;
    if (e == ELOOP) {
      char target[4096];
      const ssize_t n = ::readlink(path.c_str(), target, sizeof target - 1);
      const std::string to = n > 0 ? std::string(target, static_cast<std::size_t>(n)) : "?";
      return refusal(path + ": is a symbolic link (to " + to + "); gantryd reads " + what +
                     " only from the file itself: give its real path");
    }
    return refusal(path + ": cannot open " + what + " (" + std::strerror(e) + ")");
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int e = errno;
    ::close(fd);
    return refusal(path + ": cannot stat " + what + " (" + std::strerror(e) + ")");
  }
  const FileFacts facts{static_cast<std::uint32_t>(st.st_mode),
                        static_cast<std::uint32_t>(st.st_uid)};
  if (Status ok = check_trusted_file(facts, path, static_cast<std::uint32_t>(::geteuid()), what);
      !ok) {
    ::close(fd);
    return ok.error();
  }
  // A job of 65535 via points is a few MB of TOML; anything far larger is not a file to plan.
  constexpr off_t kMaxBytes = 64 << 20;
  if (st.st_size > kMaxBytes) {
    ::close(fd);
    return refusal(path + ": " + std::to_string(st.st_size) + " bytes, more than the 64 MiB " +
                   what + " may have");
  }
  std::string text;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      return refusal(path + ": cannot read " + what + " (" + std::strerror(e) + ")");
    }
    text.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return text;
}

}  // namespace gantry::daemon::config
