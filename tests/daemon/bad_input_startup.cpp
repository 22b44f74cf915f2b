// The rows of docs/bad-input.md for gantryd's own start-up (the real binary), the owner check of
// the files it reads and the local control socket.

#include <grp.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bad_input_rows.hpp"
#include "control_client.hpp"
#include "gantry/can/frame_text.hpp"
#include "gantry/config/config.hpp"
#include "gantry/config/file_permissions.hpp"
#include "gantry/job_file.hpp"
#include "gantry/motion/axis_group.hpp"
#include "gantry/planner.hpp"
#include "gantry/protocol/checksum.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "gantry/protocol/machine_envelope.hpp"
#include "gantry/protocol/reply_text.hpp"
#include "gantry/runtime/control_socket.hpp"
#include "gantry/runtime/rt_thread.hpp"

namespace gantry::daemon::bad_input {

using protocol::ProtocolError;

namespace {

struct Run {
  int exit_code = -1;
  std::vector<std::string> log;  // without the time stamps
};

Run run_gantryd(const std::string& dir, const std::string& args) {
  const std::string cmd = "cd '" + dir + "' && timeout 60 '" GANTRY_GANTRYD "' " + args + " 2>&1";
  Run r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::string out;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::istringstream in(out);
  for (std::string l; std::getline(in, l);) {
    // "2026-12-14 07:31:09.650 error ...": drop the date and the time.
    if (l.size() > 24 && l[4] == '-' && l[10] == ' ' && l[19] == '.') l = l.substr(24);
    r.log.push_back(l);
  }
  return r;
}

}  // namespace

Rows startup_rows() {
  namespace fs = std::filesystem;
  char tmpl[] = "/tmp/gantry-bad-input-XXXXXX";
  const char* made = ::mkdtemp(tmpl);
  EXPECT_NE(made, nullptr);
  if (!made) return {};
  const std::string dir = made;
  const std::string good = example_text();
  auto put = [&](const std::string& name, const std::string& text, mode_t mode) {
    write_text(dir + "/" + name, text);
    ::chmod((dir + "/" + name).c_str(), mode);
  };
  struct Case {
    std::string what;
    std::string args;
    int exit_code;
    std::string message;  // the one line gantryd logs ("" when another row shows it)
  };
  put("gantryd.toml", good, 0644);
  put("group.toml", good, 0664);
  put("others.toml", good, 0646);
  put("all.toml", good, 0666);
  put("syntax.toml", edit(good, "interface", "interface = \"can0").text, 0644);
  put("range.toml", edit(good, "bitrate", "bitrate = 2000000").text, 0644);
  fs::create_directory(dir + "/dir.toml");
  fs::create_symlink("gantryd.toml", dir + "/link.toml");
  EXPECT_EQ(::mkfifo((dir + "/fifo.toml").c_str(), 0644), 0);
  const std::string nan_job = edit(kJobFile, "  [ 50.0", "  [ nan,  20.0,  5.0],").text;
  put("nan.toml", nan_job, 0644);
  put("outside.toml", edit(kJobFile, "  [200.0", "  [200.0, 100.0, 130.0],").text, 0644);
  put("fast.toml",
      std::string(kJobFile) + "[limits]\nvelocity = 300\nacceleration = 2400\njerk = 2400\n", 0644);
  put("timed.toml", std::string(kJobFile) + "durations = [0.5, 0.5, 0.5]\n", 0644);
  put("writable.toml", kJobFile, 0664);
  fs::create_symlink("outside.toml", dir + "/jlink.toml");
  put("points.toml", edit(kJobFile, "points", many_points(1001), 6).text, 0644);
  {  // The job: 1000 via points x 100000 repetitions.
    std::string big = edit(kJobFile, "points", many_points(1000), 6).text;
    put("big.toml", big + "[cycle]\nrepetitions = 100000\n", 0644);
  }
  {  // A drive's EDS that refuses the boot, one that is broken, one that is missing.
    const std::string sim_eds = read_text(GANTRY_SOURCE_DIR "/examples/gantry-sim.eds");
    const std::string at = "\n[607A]\n";
    std::string ro = sim_eds;
    const std::size_t access = ro.find("AccessType=rw", ro.find(at));
    ro.replace(access, 13, "AccessType=ro");
    put("ro-target.eds", ro, 0644);
    put("no-parent.eds",
        sim_eds + "\n[3000sub1]\nParameterName=orphan\nDataType=0x0005\nAccessType=rw\n", 0644);
    put("sim.eds", sim_eds, 0644);
    auto with_eds = [&](const std::string& eds, const std::string& extra = "") {
      return good + "\n[drives.2]\neds = \"" + eds + "\"\n" + extra;
    };
    put("eds-ro.toml", with_eds("ro-target.eds"), 0644);
    put("eds-broken.toml", with_eds("no-parent.eds"), 0644);
    put("eds-missing.toml", with_eds("missing.eds"), 0644);
    put("eds-vendor.toml",
        with_eds("sim.eds", "\n[[drives.2.sdo]]\nindex = 0x2000\nsubindex = 1\nvalue = 300\n"),
        0644);
  }
  const std::vector<Case> cases = {
      {"[drives.2] `eds` whose 0x607A is ro (the boot maps it into RPDO1)", "--config eds-ro.toml",
       2,
       "error eds-ro.toml: refusing to start: node 2: 0x607A:00 'target position' is ro in the "
       "EDS, the boot maps it into RPDO1 (needs rw, wo or rww) (EDS ro-target.eds)"},
      {"[drives.2] `eds` with a sub-object without its object", "--config eds-broken.toml", 2,
       "error eds-broken.toml: refusing to start: node 2 (axis y): EDS: no-parent.eds:1409: "
       "[3000sub1] sub-object without its object: there is no section [3000]"},
      {"[drives.2] `eds` names a file that does not exist", "--config eds-missing.toml", 2,
       "error eds-missing.toml: refusing to start: node 2 (axis y): EDS: missing.eds: cannot open "
       "the EDS (No such file or directory)"},
      {"[[drives.2.sdo]] 0x2000:01 = 300 (UNSIGNED8 in the EDS)", "--config eds-vendor.toml", 2,
       ""},
      {"`--config` names a file that does not exist", "--config missing.toml", 2,
       "error missing.toml: cannot open the configuration (No such file or directory)"},
      {"`--config` names a symbolic link (to gantryd.toml)", "--config link.toml", 2,
       "error link.toml: is a symbolic link (to gantryd.toml); gantryd reads the configuration "
       "only from the file itself: give its real path"},
      {"`--config` names a FIFO (it would block a reader)", "--config fifo.toml", 2,
       "error fifo.toml: is not a regular file"},
      {"the configuration is writable by the group (0664)", "--config group.toml", 2,
       "error group.toml: mode 0664 lets the group write the configuration; refusing it (fix "
       "with: chmod go-w group.toml)"},
      {"the configuration is writable by others (0646)", "--config others.toml", 2,
       "error others.toml: mode 0646 lets others write the configuration; refusing it (fix with: "
       "chmod go-w others.toml)"},
      {"the configuration is writable by everyone (0666)", "--config all.toml", 2,
       "error all.toml: mode 0666 lets group and others write the configuration; refusing it (fix "
       "with: chmod go-w all.toml)"},
      {"`--config` names a directory", "--config dir.toml", 2,
       "error dir.toml: is not a regular file"},
      {"the configuration has a syntax error (`interface = \"can0`)", "--config syntax.toml", 2,
       ""},
      {"the configuration has a value out of range (`bitrate = 2000000`)", "--config range.toml", 2,
       "error range.toml:7: can.bitrate: must be from 10000 to 1000000, got 2000000"},
      {"`--job` names a file that does not exist", "--config gantryd.toml --job missing.toml", 2,
       "error missing.toml: cannot open the job file (No such file or directory)"},
      {"`--job` names a symbolic link (to outside.toml)", "--config gantryd.toml --job jlink.toml",
       2,
       "error jlink.toml: is a symbolic link (to outside.toml); gantryd reads the job file only "
       "from the file itself: give its real path"},
      {"the `--job` file is writable by the group (0664)",
       "--config gantryd.toml --job writable.toml", 2,
       "error writable.toml: mode 0664 lets the group write the job file; refusing it (fix with: "
       "chmod go-w writable.toml)"},
      {"`--job` with point 1 x = `nan`", "--config gantryd.toml --job nan.toml", 2,
       "error nan.toml:5: points[1][0]: must be a finite number"},
      {"`--job` with point 3 z = 130 mm (z soft limits -20..120)",
       "--config gantryd.toml --job outside.toml", 1,
       "error outside.toml: refused: via point 3 z = 130.000 mm is outside the workspace "
       "[-20.000, 120.000] mm (outside_workspace)"},
      {"`--job` with `[limits]` `velocity = 300` (machine 225)",
       "--config gantryd.toml --job fast.toml", 1, ""},
      {"`--job` with 1001 via points (max_job_points = 1000)",
       "--config gantryd.toml --job points.toml", 1,
       "error points.toml: refused: the job has 1001 via points, more than max_job_points = 1000 "
       "(too_many_points)"},
      {"`--job` with 1000 via points x 100000 repetitions (once an abort on std::bad_alloc)",
       "--config gantryd.toml --job big.toml", 1,
       "error big.toml: refused: the job has 99900000 segments (999 per cycle x 100000 "
       "repetitions), more than max_job_segments = 100000 (at most 100 repetitions of this cycle) "
       "(too_many_segments)"},
      {"`--job` with fixed `durations` (the daemon only plans time-optimally)",
       "--config gantryd.toml --job timed.toml", 1,
       "error timed.toml: refused: the job file gives durations; gantryd plans every job "
       "time-optimally (fixed durations are for `gantryctl plan`); remove `durations` to run it"},
  };
  Rows rows;
  for (const auto& c : cases)
    [&] {
      SCOPED_TRACE(c.what);
      const Run r = run_gantryd(dir, c.args);
      EXPECT_EQ(r.exit_code, c.exit_code);
      // One line, the error: nothing else was done (no bus opened, no thread started).
      ASSERT_EQ(r.log.size(), 1u) << (r.log.empty() ? "" : r.log.back());
      EXPECT_EQ(r.log[0].rfind("error ", 0), 0u) << r.log[0];
      if (!c.message.empty()) {
        EXPECT_EQ(r.log[0], c.message);
      }
      rows.push_back({c.what + ": `gantryd " + c.args + "`", "gantryd start-up",
                      "exit " + std::to_string(r.exit_code) + ", " + code_span(r.log[0])});
    }();
  // The same binary and folder accept the good file.
  const Run ok = run_gantryd(dir, "--config gantryd.toml --check-config");
  EXPECT_EQ(ok.exit_code, 0);
  EXPECT_EQ(ok.log.size(), 1u);
  if (!ok.log.empty()) {
    EXPECT_NE(ok.log[0].find("configuration is usable"), std::string::npos);
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return rows;
}

// --- who owns the file -------------------------------------------------------------------------

// The owner check decides from what fstat says (config::check_trusted_file); the rows use made-up
// ids, so that the page is the same whoever runs the test. GantrydRefusesAFileOfAnotherOwner
// runs the binary on a file that is really owned by someone else.
Rows owner_rows() {
  constexpr std::uint32_t kService = 4243, kOther = 4242;
  struct Case {
    std::string what;
    config::FileFacts facts;
    const char* file;
  };
  const Case cases[] = {
      {"the configuration is owned by uid 4242, gantryd runs as uid 4243",
       {0100640, kOther},
       "the configuration"},
      {"the `--job` file is owned by uid 4242, gantryd runs as uid 4243",
       {0100644, kOther},
       "the job file"},
  };
  Rows rows;
  for (const auto& c : cases) {
    auto m = config::check_trusted_file(c.facts, "f.toml", kService, c.file);
    EXPECT_FALSE(m) << c.what;
    if (m) continue;
    rows.push_back(
        {c.what, "file check (gantryd start-up)", "exit 2, " + code_span("error " + m.message())});
  }
  // Root and the service user may own it.
  EXPECT_TRUE(config::check_trusted_file({0100640, 0}, "f.toml", kService, "the configuration"));
  EXPECT_TRUE(
      config::check_trusted_file({0100640, kService}, "f.toml", kService, "the configuration"));
  return rows;
}

TEST(BadInput, GantrydRefusesAFileOfAnotherOwner) {
  if (::geteuid() != 0) {
    GTEST_SKIP() << "needs root to give a file to another user (CI runs as root); the rule itself "
                    "is checked by BadInput.TheTableInTheDocsIsCurrent";
  }
  char tmpl[] = "/tmp/gantry-owner-XXXXXX";
  const char* made = ::mkdtemp(tmpl);
  ASSERT_NE(made, nullptr);
  const std::string dir = made;
  write_text(dir + "/gantryd.toml", example_text());
  write_text(dir + "/job.toml", kJobFile);
  ASSERT_EQ(::chown((dir + "/gantryd.toml").c_str(), 65534, 65534), 0);
  auto r = run_gantryd(dir, "--config gantryd.toml --check-config");
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.log.size(), 1u);
  EXPECT_NE(r.log[0].find("error gantryd.toml: owned by uid 65534"), std::string::npos) << r.log[0];
  EXPECT_NE(r.log[0].find("(fix with: chown root gantryd.toml)"), std::string::npos) << r.log[0];
  ASSERT_EQ(::chown((dir + "/gantryd.toml").c_str(), 0, 0), 0);
  ASSERT_EQ(::chown((dir + "/job.toml").c_str(), 65534, 65534), 0);
  r = run_gantryd(dir, "--config gantryd.toml --job job.toml");
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.log.size(), 1u);
  EXPECT_NE(r.log[0].find("error job.toml: owned by uid 65534"), std::string::npos) << r.log[0];
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

// --- the local control socket -----------------------------------------------------------------

Rows control_socket_rows() {
  Rows rows;
  char tmpl[] = "/tmp/gantry-bad-socket-XXXXXX";
  const char* made = ::mkdtemp(tmpl);
  EXPECT_NE(made, nullptr);
  if (!made) return rows;
  const std::string dir = made;
  auto shown = [&](std::string text) {  // the scratch folder as DIR, so the page stays the same
    for (std::size_t at; (at = text.find(dir)) != std::string::npos;)
      text.replace(at, dir.size(), "DIR");
    return text;
  };
  {  // gantryd's start-up: the configured path is not a socket it may take.
    const std::string with_socket =
        edit(example_text(), "control_socket", "control_socket = \"" + dir + "/control\"").text;
    write_text(dir + "/gantryd.toml", with_socket);
    write_text(dir + "/control", "a file someone keeps here\n");
    const std::string listening = dir + "/live";
    const int l = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s", listening.c_str());
    EXPECT_EQ(::bind(l, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(::listen(l, 1), 0);
    write_text(
        dir + "/live.toml",
        edit(example_text(), "control_socket", "control_socket = \"" + listening + "\"").text);
    const struct {
      std::string what, config, message;
    } cases[] = {
        {"`[access] control_socket` names a regular file", "gantryd.toml",
         "exists and is not a socket; it is left alone"},
        {"`[access] control_socket` names a socket another process listens on", "live.toml",
         "another process listens on it (a second gantryd?)"},
    };
    for (const auto& c : cases) {
      SCOPED_TRACE(c.what);
      Run r = run_gantryd(dir, "--config " + c.config);
      EXPECT_EQ(r.exit_code, 2);
      // Not root, gantryd warns first that it could not lock its memory: that line depends on
      // who runs the test, not on the socket.
      std::erase_if(r.log,
                    [](const std::string& line) { return line.rfind("warning mlockall", 0) == 0; });
      EXPECT_EQ(r.log.size(), 1u) << (r.log.empty() ? "" : r.log.back());
      if (r.log.empty()) continue;
      EXPECT_NE(r.log[0].find(c.message), std::string::npos) << r.log[0];
      rows.push_back({c.what + ": `gantryd --config " + c.config + "`", "gantryd start-up",
                      "exit 2, " + code_span(shown(r.log[0]))});
    }
    ::close(l);
    std::ifstream kept(dir + "/control");
    std::string line;
    std::getline(kept, line);
    EXPECT_EQ(line, "a file someone keeps here");  // left alone
  }
  {  // A peer outside root, gantryd's user and the group (made-up ids: the page is the same for
     // whoever runs it; tests/runtime/control_socket_test.cpp connects as another user).
    auto why = runtime::check_peer({4711, 4242, 4242, {27}}, 4243, 4244, "gantryd");
    EXPECT_FALSE(why);
    rows.push_back(
        {"a client of uid 4242 (gid 4242, groups 27) connects; gantryd runs as uid 4243, "
         "the socket's group gantryd is gid 4244",
         "control socket (peer check)",
         "error message to the client, connection closed, the log says: " +
             code_span("control socket: " + why.message())});
  }
  {  // Messages gantryd cannot take: an error to the client, and the connection is closed.
    runtime::ControlSocketOptions o;
    o.path = dir + "/ctl";
    const group* own = ::getgrgid(::getegid());  // a group the socket may be given to
    o.group = own ? own->gr_name : "root";
    auto sock = runtime::ControlSocket::open(o, nullptr);
    EXPECT_TRUE(sock);
    if (!sock) return rows;
    const struct {
      std::string what;
      std::vector<std::uint8_t> bytes;
    } cases[] = {
        {"a header of version 7", {7, 1, 0, 0, 2, 0, 0, 0, 0x46, 0x01}},
        {"a header with reserved byte 2 set", {1, 1, 1, 0, 2, 0, 0, 0, 0x46, 0x01}},
        {"a payload length of 16 MiB", {1, 1, 0, 0, 0, 0, 0, 1}},
        {"a command of 9 bytes", {1, 1, 0, 0, 9, 0, 0, 0, 1, 7, 3, 0, 4, 0, 1, 0, 0}},
        {"a reply (type 2) sent to gantryd", {1, 2, 0, 0, 4, 0, 0, 0, 0x80, 0, 0x46, 0}},
        {"type 16 (kept for bulk data)", {1, 16, 0, 0, 0, 0, 0, 0}},
    };
    for (const auto& c : cases) {
      SCOPED_TRACE(c.what);
      auto client = cli::ControlClient::connect(o.path, 0x681);
      EXPECT_TRUE(client);
      if (!client) continue;
      EXPECT_EQ(::send(client.value()->fd(), c.bytes.data(), c.bytes.size(), 0),
                static_cast<ssize_t>(c.bytes.size()));
      std::optional<can::Frame> taken;
      for (int i = 0; i < 2000 && !client.value()->closed(); ++i) {
        if (auto f = sock.value()->receive(runtime::monotonic_now_ns())) taken = f;
        sock.value()->flush();
        client.value()->receive();
        ::usleep(500);
      }
      EXPECT_FALSE(taken.has_value());  // nothing reached the state machine
      EXPECT_TRUE(client.value()->closed().has_value());
      rows.push_back({"control socket message: " + c.what, "control socket (framing)",
                      "error message " + code_span(client.value()->closed().value_or("?")) +
                          ", connection closed, nothing taken"});
    }
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return rows;
}

// --- the table ----------------------------------------------------------------------------------

}  // namespace gantry::daemon::bad_input
