// The gantry-sim command line: help, and a clear error with the documented exit status for each
// kind of bad invocation. (Running on a CAN interface is covered by sim_vcan_test.sh.)
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace {

struct ProgramRun {
  int status = -1;
  std::string output;
};

ProgramRun run_sim(const std::string& args) {
  ProgramRun r;
  const std::string cmd = std::string(GANTRY_SIM_BIN) + " " + args + " 2>&1 < /dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 512> buf{};
  while (fgets(buf.data(), buf.size(), p) != nullptr) r.output += buf.data();
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

TEST(GantrySimProgram, HelpDescribesOptionsAndControlCommands) {
  const ProgramRun r = run_sim("--help");
  EXPECT_EQ(r.status, 0);
  for (const char* word : {"--interface", "--nodes", "--record", "--counts-per-mm", "--mode-hz",
                           "--control", "sdo-abort", "heartbeat on|off", "SIGTERM"}) {
    EXPECT_NE(r.output.find(word), std::string::npos) << word;
  }
}

TEST(GantrySimProgram, BadCommandLinesExitWith2AndSayWhy) {
  const struct {
    const char* args;
    const char* says;
  } cases[] = {
      {"", "--interface is required"},
      {"--interface", "needs a value"},
      {"--interface vcan0 --nodes 1,0", "bad node id"},
      {"--interface vcan0 --nodes 1,2,2", "given twice"},
      {"--interface vcan0 --frobnicate", "unknown option"},
      {"--interface vcan0 --mode-hz x", "--mode-hz"},
      {"--interface vcan0 --mode-damping -1", "--mode-damping"},
      {"--interface vcan0 --loop-order 3", "--loop-order"},
      {"--interface vcan0 --counts-per-mm=0", "--counts-per-mm"},
      {"--interface vcan0 --substep-us 5000 --mode-hz 100", "--substep-us"},
      {"--interface vcan0 --mode-hz 15,12", "2 values for 3 nodes"},
      {"--interface vcan0 --nodes 4,5 --loop-order 1,3", "--loop-order"},
      {"--interface vcan0 --loop-order 1.5", "--loop-order"},
  };
  for (const auto& c : cases) {
    const ProgramRun r = run_sim(c.args);
    EXPECT_EQ(r.status, 2) << c.args << ": " << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << c.args << ": " << r.output;
  }
}

TEST(GantrySimProgram, MissingInterfaceIsARunTimeError) {
  const ProgramRun r = run_sim("--interface gsimnosuch0");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("gsimnosuch0"), std::string::npos) << r.output;
}

TEST(GantrySimProgram, PerNodeAxisValuesAreAccepted) {
  // Gets past the command line (and fails only at the interface).
  const ProgramRun r = run_sim(
      "--interface gsimnosuch0 --nodes 1,2,3 --mode-hz 15,12,20 --loop-order 1,2,2 "
      "--counts-per-mm=1000 --initial-position-mm -5,0,5.5 --reset-comm-after-heartbeat-loss");
  EXPECT_EQ(r.status, 1) << r.output;
}

}  // namespace

// The shipped examples/gantry-sim.eds is what the program writes: regenerate it with
// `gantry-sim --export-eds examples/gantry-sim.eds` when the dictionary changes.
TEST(GantrySimProgram, ExportsItsDictionaryAsTheShippedEds) {
  const ProgramRun r = run_sim("--export-eds -");
  EXPECT_EQ(r.status, 0);
  std::string shipped;
  if (FILE* f = std::fopen(GANTRY_EXAMPLES_DIR "/gantry-sim.eds", "r")) {
    std::array<char, 512> buf{};
    while (fgets(buf.data(), buf.size(), f) != nullptr) shipped += buf.data();
    std::fclose(f);
  }
  ASSERT_FALSE(shipped.empty());
  EXPECT_TRUE(r.output == shipped) << "examples/gantry-sim.eds is stale: regenerate it with "
                                      "gantry-sim --export-eds examples/gantry-sim.eds";
  const ProgramRun bad = run_sim("--export-eds /nonexistent/dir/x.eds");
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.output.find("--export-eds /nonexistent/dir/x.eds: No such file"), std::string::npos)
      << bad.output;
}
