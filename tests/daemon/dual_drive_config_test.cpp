// The configuration of a dual-drive (gantry) axis: `[axes.<name>] drives = [first, second]` with
// skew_window_mm, the second drive's scale in [drives.<node>], and every way to get it wrong
// refused with the key and the reason (docs/configuration.md, "Dual-drive axes").

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "gantry/config/bus_load.hpp"
#include "gantry/config/config.hpp"
#include "gantry/config/drive_setup.hpp"

namespace gantry::daemon::config {
namespace {

std::string example() {
  std::ifstream f(GANTRY_DUAL_EXAMPLE);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The example with `from` replaced by `to` (which must be there once).
std::string with(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string error_of(const std::string& text) {
  auto r = parse_config(text, "dual.toml");
  EXPECT_FALSE(r.is_ok()) << "accepted";
  return r.is_ok() ? "" : r.error().message;
}

TEST(DualDriveConfig, TheExampleGivesFourDrivesXTwice) {
  auto r = parse_config(example(), GANTRY_DUAL_EXAMPLE);
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  const Config& c = r.value().config;
  ASSERT_EQ(c.axes.size(), 3u);
  EXPECT_EQ(c.axes[0].node_id, 1);
  EXPECT_EQ(c.axes[0].second_node, 4);
  EXPECT_EQ(c.axes[1].second_node, 0);
  const auto drives = c.bus_drives();
  ASSERT_EQ(drives.size(), 4u);
  const int want_nodes[] = {1, 2, 3, 4}, want_axes[] = {0, 1, 2, 0};
  for (int d = 0; d < 4; ++d) {
    EXPECT_EQ(drives[d].node_id, want_nodes[d]);
    EXPECT_EQ(drives[d].axis, want_axes[d]);
  }
  // Node 4's boot: the axis's limits and homing in its own counts (sign -1, 5000 offset).
  const canopen::DriveSetup s4 = drive_setup(c, drives[3]);
  EXPECT_EQ(s4.node_id, 4);
  EXPECT_EQ(s4.homing.home_offset, 5000);
  EXPECT_EQ(s4.following_error_window, drive_setup(c, 0).following_error_window);
  EXPECT_EQ(drives[3].scale.to_counts(100.0), -95000);
}

TEST(DualDriveConfig, TodaysSingleDriveAxesHaveNoSecondDrive) {
  auto text = with(example(), "drives = [1, 4]", "node_id = 1");
  text = with(text, "skew_window_mm = 0.3\n", "");
  text = text.substr(0, text.find("# The second drive of x"));
  auto r = parse_config(text, "dual.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  EXPECT_EQ(r.value().config.bus_drives().size(), 3u);
  EXPECT_EQ(r.value().config.axes[0].second_node, 0);
}

TEST(DualDriveConfig, WrongDrivesAreRefusedWithTheKeyAndTheReason) {
  const std::string ex = example();
  struct Case {
    std::string text;
    std::string message;
  };
  const Case cases[] = {
      {with(ex, "drives = [1, 4]", "drives = [1, 4, 5]"),
       "axes.x.drives: an axis has 1 or 2 drives, got 3"},
      {with(ex, "drives = [1, 4]", "drives = [1, 2]"), "axes.y.node_id: node 2 is already axis x"},
      {with(ex, "drives = [1, 4]", "drives = [1, 1]"), "axes.x.drives: node 1 is listed twice"},
      {with(ex, "drives = [1, 4]", "drives = []"), "axes.x.drives: must be a list of 1 or 2"},
      {with(ex, "drives = [1, 4]", "drives = [1, 128]"), "axes.x.drives: must list node ids"},
      {with(ex, "drives = [1, 4]", "drives = [1, 127]"),
       "axes.x.drives: node 127 is the master's node id"},
      {with(ex, "drives = [1, 4]", "node_id = 1\ndrives = [1, 4]"),
       "axes.x.drives: give node_id (one drive) or drives = [first, second], not both"},
      {with(ex, "skew_window_mm = 0.3\n", ""), "axes.x.skew_window_mm: missing"},
      {with(ex, "skew_window_mm = 0.3\n", "skew_window_mm = 0\n"),
       "axes.x.skew_window_mm: must be positive"},
      {with(ex, "skew_window_mm = 0.3\n", "skew_window_mm = -1\n"),
       "axes.x.skew_window_mm: must be positive"},
      {with(ex, "[axes.y]\nnode_id = 2", "[axes.y]\nnode_id = 2\nskew_window_mm = 1"),
       "axes.y.skew_window_mm: only for a dual-drive axis"},
      {with(ex, "[drives.1]\neds = \"gantry-sim.eds\"",
            "[drives.1]\neds = \"gantry-sim.eds\"\nsign = -1"),
       "drives.1.sign: only for the second drive of a dual-drive axis"},
      {with(ex, "sign = -1\noffset_counts = 5000", "sign = 0\noffset_counts = 5000"),
       "drives.4.sign: must be 1 or -1"},
      {with(ex, "sign = -1\noffset_counts = 5000", "sign = -1\ncounts_per_mm = 0"),
       "drives.4.counts_per_mm: must be positive"},
      {with(ex, "sign = -1\noffset_counts = 5000", "sign = 1\noffset_counts = 2147400000"),
       "axes.x.drives: node 4 (the second drive): the workspace does not fit"},
      {with(ex, "[drives.4]", "[drives.5]"), "drives.5: node 5 is none of the axes' node ids"},
  };
  for (const Case& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_NE(e.find(c.message), std::string::npos) << "got: " << e << "\nwant: " << c.message;
  }
}

TEST(DualDriveConfig, AtMostEightDrivesOnTheBus) {
  // Six axes, three of them dual: nine drives.
  std::string text =
      with(example(), "[axes.y]\nnode_id = 2", "[axes.y]\ndrives = [2, 5]\nskew_window_mm = 1");
  text = with(text, "[axes.z]\nnode_id = 3", "[axes.z]\ndrives = [3, 6]\nskew_window_mm = 1");
  for (const char* axis : {"a", "b", "c"}) {
    const int node = 7 + (axis[0] - 'a');
    text += std::string("\n[axes.") + axis + "]\nnode_id = " + std::to_string(node) +
            "\ncounts_per_mm = 1000.0\nmin_mm = -10\nmax_mm = 100\nvelocity = 100\n"
            "acceleration = 1000\njerk = 1000\n";
  }
  EXPECT_NE(error_of(text).find("axes: 9 drives on the bus; gantryd drives at most 8"),
            std::string::npos)
      << error_of(text);
}

TEST(DualDriveConfig, TheBusLoadCountsBothDrives) {
  // A bit rate at which three drives fit the 1 ms cycle and four do not.
  BusLoadInput in;
  std::uint32_t rate = 0;
  for (std::uint32_t b = 100'000; b <= 1'000'000 && rate == 0; b += 5'000) {
    in.bitrate = b;
    in.drives = 3;
    const bool three = bus_load(in).load <= kBusLoadLimit;
    in.drives = 4;
    if (three && bus_load(in).load > kBusLoadLimit) rate = b;
  }
  ASSERT_NE(rate, 0u);
  const std::string text =
      with(example(), "bitrate = 1000000", "bitrate = " + std::to_string(rate));
  EXPECT_NE(error_of(text).find("the bus cannot carry it"), std::string::npos);
  // The same machine with x on one drive fits.
  std::string single = with(text, "drives = [1, 4]", "node_id = 1");
  single = with(single, "skew_window_mm = 0.3\n", "");
  single = single.substr(0, single.find("# The second drive of x"));
  auto r = parse_config(single, "dual.toml");
  EXPECT_TRUE(r.is_ok()) << (r.is_ok() ? "" : r.error().message);
}

}  // namespace
}  // namespace gantry::daemon::config
