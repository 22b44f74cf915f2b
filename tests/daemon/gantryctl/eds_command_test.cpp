// `gantryctl check-eds`: the shipped simulator EDS passes the boot of the defaults and of a
// configuration's nodes; an edited copy is refused with every reason and exit 1; bad command
// lines and malformed files exit 2.
#include "eds_command.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "plan_command.hpp"

namespace gantry::cli {
namespace {

constexpr const char* kSimEds = GANTRY_SOURCE_DIR "/examples/gantry-sim.eds";

struct Outcome {
  int code = -1;
  std::string out, err;
};

Outcome check_eds(std::vector<std::string> args) {
  args.insert(args.begin(), {"gantryctl", "check-eds"});
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  std::ostringstream out, err;
  Outcome r;
  r.code = run_check_eds(static_cast<int>(argv.size()), argv.data(), 2, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

std::string sim_eds() {
  std::ifstream f(kSimEds);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(CheckEds, TheSimulatorEdsPasses) {
  Outcome r = check_eds({kSimEds});
  EXPECT_EQ(r.code, kExitOk) << r.err;
  EXPECT_EQ(r.out, "ok\n");
  r = check_eds({kSimEds, "--config", GANTRY_SOURCE_DIR "/systemd/gantryd.toml"});
  EXPECT_EQ(r.code, kExitOk) << r.err;
  r = check_eds({kSimEds, "--config", GANTRY_SOURCE_DIR "/systemd/gantryd.toml", "--node", "3"});
  EXPECT_EQ(r.code, kExitOk) << r.err;
}

TEST(CheckEds, EveryRefusalIsPrinted) {
  std::string text = sim_eds();
  const auto at = text.find("AccessType=rw", text.find("\n[607A]\n"));
  text.replace(at, 13, "AccessType=ro");
  const auto map = text.find("PDOMapping=1", text.find("\n[6041]\n"));
  text.replace(map, 12, "PDOMapping=0");
  const Outcome r = check_eds({write_temp("edited.eds", text), "--node", "4"});
  EXPECT_EQ(r.code, kExitRefused);
  EXPECT_EQ(r.out,
            "node 4: 0x607A:00 'target position' is ro in the EDS, the boot maps it into RPDO1 "
            "(needs rw, wo or rww)\n"
            "node 4: 0x6041:00 'statusword' is not PDO-mappable in the EDS (PDOMapping=0), the "
            "boot maps it into TPDO1\n");
}

TEST(CheckEds, VendorWritesOfTheConfiguration) {
  const std::string config = write_temp("vendor.toml", [] {
    std::ifstream f(GANTRY_SOURCE_DIR "/systemd/gantryd.toml");
    std::stringstream s;
    s << f.rdbuf();
    return s.str() + "\n[[drives.1.sdo]]\nindex = 0x2000\nsubindex = 2\nvalue = 25000\nsize = 4\n";
  }());
  const Outcome r = check_eds({kSimEds, "--config", config});
  EXPECT_EQ(r.code, kExitRefused);
  EXPECT_EQ(r.out,
            "node 1: 0x2000:02 'motor current limit (mA)': boot step 'vendor write 0x2000:02' "
            "writes 25000, outside the EDS's LowLimit..HighLimit (0..20000)\n");
}

TEST(CheckEds, BadCommandLinesAndFiles) {
  EXPECT_EQ(check_eds({}).code, kExitUsage);
  EXPECT_EQ(check_eds({kSimEds, "--node", "0"}).code, kExitUsage);
  EXPECT_EQ(
      check_eds({kSimEds, "--config", GANTRY_SOURCE_DIR "/systemd/gantryd.toml", "--node", "9"})
          .err,
      "gantryctl check-eds: --node 9 is none of the axes' node ids in " GANTRY_SOURCE_DIR
      "/systemd/gantryd.toml\n");
  const Outcome broken = check_eds({write_temp("broken.eds", "[1000\n")});
  EXPECT_EQ(broken.code, kExitUsage);
  EXPECT_NE(broken.err.find("broken.eds:1: not a [section]"), std::string::npos) << broken.err;
  EXPECT_EQ(check_eds({"/nonexistent.eds"}).code, kExitUsage);
  const Outcome help = check_eds({"--help"});
  EXPECT_EQ(help.code, kExitOk);
  EXPECT_NE(help.out.find("Exit status: 0 ok, 1 refused"), std::string::npos);
}

}  // namespace
}  // namespace gantry::cli
