// Vendor-specific boot writes end to end, in-process: the demo configuration (its drives
// described by examples/gantry-sim.eds) with [[drives.2.sdo]] writes is checked against the EDS
// (sizes taken from it), gantryd's System boots the simulated drives, and the values are in the
// drive's manufacturer object 0x2000 afterwards; the other drives keep their defaults.

#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "gantry/config/drive_eds.hpp"
#include "gantry/runtime/system.hpp"

namespace gantry::runtime {
namespace {

namespace cfg = daemon::config;

Result<std::string> read(const std::string& path) {
  std::ifstream f(path);
  if (!f) return Error{ErrorCode::kBadInput, path + ": cannot be read"};
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(VendorWrites, ReachTheSimulatedDrive) {
  std::string text = read(GANTRY_SOURCE_DIR "/examples/demo.toml").value();
  // The demo's [drives.2] names gantry-sim.eds, relative to the examples folder.
  ASSERT_NE(text.find("[drives.2]\neds = \"gantry-sim.eds\""), std::string::npos);
  text += R"(
[[drives.2.sdo]]
index = 0x2000
subindex = 1
value = 7

[[drives.2.sdo]]
index = 0x2000
subindex = 3
value = -25
)";
  auto parsed = cfg::parse_config(text, GANTRY_SOURCE_DIR "/examples/demo-vendor.toml");
  ASSERT_TRUE(parsed) << parsed.error().message;
  cfg::Config config = parsed.value().config;
  ASSERT_NE(config.drive(2), nullptr);
  ASSERT_EQ(config.drive(2)->sdo.size(), 2u);
  EXPECT_EQ(config.drive(2)->sdo[0].size, 0);  // not given: the EDS has it
  EXPECT_EQ(cfg::check_drive_eds(config, read), std::vector<std::string>{});
  EXPECT_EQ(config.drive(2)->sdo[0].size, 1);  // UNSIGNED8
  EXPECT_EQ(config.drive(2)->sdo[1].size, 2);  // INTEGER16

  auto created = System::create(config, spdlog::create<spdlog::sinks::null_sink_mt>("vendor"), {});
  ASSERT_TRUE(created) << created.error().message;
  System& sys = *created.value();
  sys.start();
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!sys.shared().booted.load() && std::chrono::steady_clock::now() < until) {
    sys.housekeeping(monotonic_now_ns());
    sys.wait(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(sys.shared().booted.load()) << "the drives did not boot";
  sys.stop();
  std::lock_guard lock(sys.sim()->mutex());
  const auto& drives = sys.sim()->network().drives();
  ASSERT_EQ(drives.size(), 3u);
  EXPECT_EQ(drives[1]->dictionary().get(sim::kVendorParameters, 1), 7);
  EXPECT_EQ(drives[1]->dictionary().get(sim::kVendorParameters, 3), -25);
  EXPECT_EQ(drives[1]->dictionary().get(sim::kVendorParameters, 2), 3000);  // not written
  EXPECT_EQ(drives[0]->dictionary().get(sim::kVendorParameters, 1), 4);     // node 1: default
}

}  // namespace
}  // namespace gantry::runtime
