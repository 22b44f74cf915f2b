// The local control socket: its file (mode 0660, only its own socket ever removed), the peer
// check, the framing, and gantryd taking every command through it while the bus may only ask
// for the status and stop (gantryctl's client against the daemon's System, in-process).

#include "gantry/runtime/control_socket.hpp"

#include <grp.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "control_client.hpp"
#include "gantry/job_file.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "gantry/protocol/reply.hpp"
#include "gantry/runtime/rt_thread.hpp"
#include "gantry/runtime/system.hpp"

namespace gantry::runtime {
namespace {

namespace fs = std::filesystem;
namespace proto = daemon::protocol;
using Clock = std::chrono::steady_clock;

// The group the test runs in: the socket can be given to it whoever runs the test.
std::string own_group() {
  const group* g = ::getgrgid(::getegid());
  return g ? g->gr_name : "root";
}

std::shared_ptr<spdlog::logger> quiet_log() {
  auto log = spdlog::get("control_socket_test");
  return log ? log : spdlog::create<spdlog::sinks::null_sink_mt>("control_socket_test");
}

class ControlSocketFile : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/gantry-ctl-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    options_.path = dir_ + "/control";
    options_.group = own_group();
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string dir_;
  ControlSocketOptions options_;
};

TEST_F(ControlSocketFile, IsASocketOfMode0660AndGoesAwayWithTheDaemon) {
  {
    auto s = ControlSocket::open(options_, quiet_log());
    ASSERT_TRUE(s) << s.error().message;
    struct stat st {};
    ASSERT_EQ(::lstat(options_.path.c_str(), &st), 0);
    EXPECT_TRUE(S_ISSOCK(st.st_mode));
    EXPECT_EQ(st.st_mode & 07777, 0660u);
  }
  EXPECT_FALSE(fs::exists(fs::symlink_status(options_.path)));
}

TEST_F(ControlSocketFile, LeavesWhatIsNotASocketAlone) {
  std::ofstream(options_.path) << "precious\n";
  auto s = ControlSocket::open(options_, quiet_log());
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "control socket " + options_.path +
                                   ": exists and is not a socket; it is left alone (remove it, or "
                                   "set [access] control_socket to another path)");
  std::ifstream in(options_.path);
  std::string text;
  std::getline(in, text);
  EXPECT_EQ(text, "precious");
}

TEST_F(ControlSocketFile, ReplacesALeftOverSocketButNotALiveOne) {
  auto first = ControlSocket::open(options_, quiet_log());
  ASSERT_TRUE(first);
  auto second = ControlSocket::open(options_, quiet_log());
  ASSERT_FALSE(second);
  EXPECT_NE(second.error().message.find("another process listens on it"), std::string::npos);
  // A socket file nobody listens on (a daemon that was killed) is replaced.
  const int s = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  const std::string stale = dir_ + "/stale";
  std::strcpy(a.sun_path, stale.c_str());
  ASSERT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ::close(s);
  options_.path = stale;
  EXPECT_TRUE(ControlSocket::open(options_, quiet_log()));
}

TEST_F(ControlSocketFile, NeverRemovesAFileThatTookItsPlace) {
  {
    auto s = ControlSocket::open(options_, quiet_log());
    ASSERT_TRUE(s);
    fs::remove(options_.path);
    std::ofstream(options_.path) << "someone else's\n";
  }
  EXPECT_TRUE(fs::is_regular_file(options_.path));
}

TEST(ControlSocketPeer, RootTheServiceUserAndTheGroupMayConnect) {
  const std::uint32_t service = 998, group = 997;
  EXPECT_TRUE(check_peer({1, 0, 0, {}}, service, group, "gantryd"));
  EXPECT_TRUE(check_peer({1, service, 100, {}}, service, group, "gantryd"));
  EXPECT_TRUE(check_peer({1, 1000, group, {}}, service, group, "gantryd"));
  EXPECT_TRUE(check_peer({1, 1000, 1000, {27, group}}, service, group, "gantryd"));
  auto why = check_peer({4711, 1000, 1000, {27, 100}}, service, group, "gantryd");
  ASSERT_FALSE(why);
  EXPECT_EQ(why.code(), ErrorCode::kBadInput);
  EXPECT_EQ(why.message(),
            "refused: process 4711 (uid 1000, gid 1000) is not root, not gantryd's user (uid "
            "998) and not in group gantryd (gid 997)");
}

// Reads what the daemon's side sends until `done`, serving the socket meanwhile.
bool serve_until(ControlSocket& s, const std::function<bool()>& done, double seconds = 5.0) {
  const auto until = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < until) {
    while (s.receive(monotonic_now_ns())) {
    }
    s.flush();
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return done();
}

TEST_F(ControlSocketFile, AnotherUserIsRefusedWithTheReason) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to connect as another user (CI runs as root)";
  ::chmod(dir_.c_str(), 0755);  // the folder must let the other user reach the socket
  auto s = ControlSocket::open(options_, quiet_log());
  ASSERT_TRUE(s);
  ::chmod(options_.path.c_str(), 0666);  // past the file mode: the peer check still refuses
  int pipefd[2];
  ASSERT_EQ(::pipe(pipefd), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(pipefd[0]);
    if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(3);
    auto c = cli::ControlClient::connect(options_.path, 0x681);
    if (!c) ::_exit(4);
    const auto until = Clock::now() + std::chrono::seconds(5);
    while (!c.value()->closed() && Clock::now() < until) {
      c.value()->receive();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    const std::string why = c.value()->closed().value_or("");
    (void)!::write(pipefd[1], why.data(), why.size());
    ::_exit(0);
  }
  ::close(pipefd[1]);
  serve_until(*s.value(), [&] {
    int status = 0;
    return ::waitpid(child, &status, WNOHANG) == child;
  });
  char buf[512] = {};
  const ssize_t n = ::read(pipefd[0], buf, sizeof buf - 1);
  ::close(pipefd[0]);
  ASSERT_GT(n, 0);
  EXPECT_EQ(std::string(buf).rfind("refused: process ", 0), 0u) << buf;
  EXPECT_NE(std::string(buf).find("(uid 65534, gid 65534) is not root"), std::string::npos) << buf;
}

TEST_F(ControlSocketFile, ABrokenHeaderEndsTheConnectionWithAReason) {
  auto s = ControlSocket::open(options_, quiet_log());
  ASSERT_TRUE(s);
  auto c = cli::ControlClient::connect(options_.path, 0x681);
  ASSERT_TRUE(c);
  const std::uint8_t bad[8] = {7, 1, 0, 0, 2, 0, 0, 0};  // version 7
  ASSERT_EQ(::send(c.value()->fd(), bad, sizeof bad, 0), 8);
  ASSERT_TRUE(serve_until(*s.value(), [&] {
    c.value()->receive();
    return c.value()->closed().has_value();
  }));
  EXPECT_EQ(*c.value()->closed(), "control message version 7, expected 1");
}

TEST_F(ControlSocketFile, CommandsComeInAsFramesAndRepliesGoToEveryClient) {
  auto s = ControlSocket::open(options_, quiet_log());
  ASSERT_TRUE(s);
  auto a = cli::ControlClient::connect(options_.path, 0x681);
  auto b = cli::ControlClient::connect(options_.path, 0x681);
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a.value()->send(proto::encode_command(proto::Power{true}, 0x680)),
            can::SendResult::kSent);
  std::optional<can::Frame> got;
  const auto until = Clock::now() + std::chrono::seconds(5);
  while (!(got && s.value()->clients() == 2) && Clock::now() < until) {
    if (auto f = s.value()->receive(monotonic_now_ns())) got = f;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(s.value()->clients(), 2);
  EXPECT_EQ(*got, proto::encode_command(proto::Power{true}, 0x680));
  const can::Frame reply = proto::encode_reply(proto::Accepted{0, 0x46, 0}, 0x681);
  s.value()->send(reply);
  std::optional<can::ReceivedFrame> ra, rb;
  ASSERT_TRUE(serve_until(*s.value(), [&] {
    if (!ra) ra = a.value()->receive();
    if (!rb) rb = b.value()->receive();
    return ra && rb;
  }));
  EXPECT_EQ(ra->frame, reply);
  EXPECT_EQ(rb->frame, reply);
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// gantryd on the in-process bus, its bus locked down to STATUS and STOP: through the control
// socket the drives are powered, a job is sent, planned, run and done, with the replies the bus
// would carry.
TEST_F(ControlSocketFile, TheDaemonTakesEveryCommandThroughIt) {
  std::string text = read_text(std::string(GANTRY_SOURCE_DIR) + "/examples/demo.toml");
  text.replace(text.find("status_period_ms = 250"), 22, "status_period_ms = 250\nbus_jobs = false");
  text += "\n[access]\nbus_commands = [\"status\", \"stop\"]\ncontrol_socket = \"" + options_.path +
          "\"\ncontrol_group = \"" + own_group() + "\"\n";
  auto config = daemon::config::parse_config(text, "demo.toml");
  ASSERT_TRUE(config) << config.error().message;
  SystemOptions so;
  so.realtime = false;
  auto sys = System::create(config.value().config, quiet_log(), so);
  ASSERT_TRUE(sys) << sys.error().message;
  System& g = *sys.value();
  ASSERT_NE(g.control_socket(), nullptr);
  g.start();
  auto client = cli::ControlClient::connect(options_.path, 0x681);
  ASSERT_TRUE(client) << client.error().message;
  cli::ControlClient& c = *client.value();
  std::vector<proto::Reply> replies;
  auto run_until = [&](const std::function<bool()>& done, double seconds) {
    const auto until = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < until) {
      g.housekeeping(monotonic_now_ns());
      while (auto f = c.receive()) {
        if (auto r = proto::decode_reply(f->frame)) replies.push_back(*r);
      }
      if (done()) return true;
      g.wait(std::chrono::milliseconds(1));
    }
    return done();
  };
  auto has = [&](const proto::Reply& want) {
    return std::find(replies.begin(), replies.end(), want) != replies.end();
  };
  ASSERT_TRUE(run_until([&] { return g.shared().booted.load(); }, 10.0));
  c.send(proto::encode_command(proto::Power{true}, 0x680));
  ASSERT_TRUE(
      run_until([&] { return g.controller().state() == motion::State::kStandstill; }, 10.0));
  EXPECT_TRUE(has(proto::Reply(proto::Accepted{0, 0x46, 0})));
  Job job;  // the 2 s job of docs/job-protocol.md's session, from where the gantry stands
  job.request.via_points.resize(4, 3);
  job.request.via_points << 0, 0, 0, 50, 20, 5, 120, 60, 10, 200, 100, 0;
  proto::EncodeOptions eo;
  eo.job_id = 3;
  eo.start_when_planned = true;
  auto frames = proto::encode_job(job, eo);
  ASSERT_TRUE(frames);
  for (const auto& f : frames.value()) ASSERT_EQ(c.send(f), can::SendResult::kSent);
  ASSERT_TRUE(run_until(
      [&] {
        return std::any_of(replies.begin(), replies.end(), [](const proto::Reply& r) {
          return std::holds_alternative<proto::Done>(r);
        });
      },
      30.0));
  EXPECT_TRUE(has(proto::Reply(proto::Accepted{3, 0x01, 0})));  // BEGIN
  EXPECT_TRUE(has(proto::Reply(proto::Accepted{3, 0x40, 0})));  // COMMIT
  const auto done = std::find_if(replies.begin(), replies.end(), [](const proto::Reply& r) {
    return std::holds_alternative<proto::Done>(r);
  });
  EXPECT_EQ(std::get<proto::Done>(*done).job, 3);
  EXPECT_EQ(std::get<proto::Done>(*done).outcome, proto::Outcome::kCompleted);
  EXPECT_FALSE(c.closed());
  g.stop();
}

}  // namespace
}  // namespace gantry::runtime
