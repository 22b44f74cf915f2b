// gantry-sim's control socket: mode 0600, only root and the simulator's user are answered, and
// only a socket is ever removed (a left-over one at start, its own at the end).

#include "control_socket.hpp"

#include <grp.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

namespace gantry::sim {
namespace {

namespace fs = std::filesystem;

class SimControlSocket : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/gantry-sim-ctl-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    path_ = dir_ + "/ctl.sock";
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A bound client socket at `name` in the folder.
  int client(const std::string& name) {
    const int s = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s/%s", dir_.c_str(), name.c_str());
    EXPECT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    timeval tv{5, 0};
    ::setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    return s;
  }
  void send_to(int s, const std::string& text) {
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path_.c_str());
    ASSERT_EQ(::sendto(s, text.data(), text.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a),
              static_cast<ssize_t>(text.size()));
  }
  std::optional<ControlSocket::Datagram> wait_datagram(ControlSocket& c, std::string* refusal) {
    for (int i = 0; i < 5000; ++i) {
      if (auto d = c.receive(refusal)) return d;
      if (!refusal->empty()) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return std::nullopt;
  }
  std::string dir_, path_;
};

TEST_F(SimControlSocket, IsMode0600AndAnswersItsOwnUser) {
  auto opened = ControlSocket::open(path_);
  ASSERT_TRUE(opened) << opened.error().message;
  std::unique_ptr<ControlSocket> c = std::move(opened).value();
  struct stat st {};
  ASSERT_EQ(::lstat(path_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0600u);
  const int s = client("me.sock");
  send_to(s, "status");
  std::string refusal;
  auto d = wait_datagram(*c, &refusal);
  ASSERT_TRUE(d) << refusal;
  EXPECT_EQ(d->text, "status");
  c->reply(*d, "ok");
  char buf[64] = {};
  ASSERT_EQ(::recv(s, buf, sizeof buf, 0), 2);
  EXPECT_STREQ(buf, "ok");
  ::close(s);
  c.reset();
  EXPECT_FALSE(fs::exists(fs::symlink_status(path_)));  // its own socket goes with it
}

TEST_F(SimControlSocket, NeverRemovesWhatIsNotItsSocket) {
  std::ofstream(path_) << "keep me\n";
  const auto refused = ControlSocket::open(path_);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::kUnavailable);
  EXPECT_EQ(refused.error().message,
            "control socket " + path_ + ": exists and is not a socket; it is left alone");
  EXPECT_TRUE(fs::is_regular_file(path_));
  fs::remove(path_);
  {
    const auto c = ControlSocket::open(path_);
    ASSERT_TRUE(c) << c.error().message;
    const auto second = ControlSocket::open(path_);  // bound by `c`: not taken over
    ASSERT_FALSE(second);
    EXPECT_NE(second.error().message.find("another process uses it"), std::string::npos)
        << second.error().message;
    fs::remove(path_);
    std::ofstream(path_) << "placed later\n";
  }
  EXPECT_TRUE(fs::is_regular_file(path_));  // not removed at the end either
}

TEST_F(SimControlSocket, ReplacesALeftOverSocket) {
  // A simulator killed with SIGKILL leaves its socket file, with nobody bound to it.
  const int s = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path_.c_str());
  ASSERT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ::close(s);  // the file stays, nobody is bound
  const auto c = ControlSocket::open(path_);
  EXPECT_TRUE(c) << c.error().message;
}

TEST_F(SimControlSocket, AnotherUserIsRefused) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to send as another user (CI runs as root)";
  auto opened = ControlSocket::open(path_);
  ASSERT_TRUE(opened) << opened.error().message;
  std::unique_ptr<ControlSocket> c = std::move(opened).value();
  ::chmod(dir_.c_str(), 0777);
  ::chmod(path_.c_str(), 0666);  // past the file mode: the sender check still refuses
  const pid_t child = ::fork();
  if (child == 0) {
    if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(3);
    const int s = client("other.sock");
    send_to(s, "all silent on");
    char buf[256] = {};
    const ssize_t n = ::recv(s, buf, sizeof buf - 1, 0);
    ::_exit(n > 0 && std::strncmp(buf, "error: refused: uid 65534", 25) == 0 ? 0 : 1);
  }
  std::string refusal;
  EXPECT_FALSE(wait_datagram(*c, &refusal));
  EXPECT_EQ(refusal, "refused: uid 65534 is not root or gantry-sim's user (uid 0)");
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the sender was not told";
}

}  // namespace
}  // namespace gantry::sim
