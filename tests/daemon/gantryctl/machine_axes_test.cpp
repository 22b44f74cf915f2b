// gantryctl's axis names: from --config's [axes.*] tables (an XY table's y is axis 1, a c after
// z is axis 3), else the default names x, y, z, a, b, c by axis number; numbers 0..n-1 too.

#include "machine_axes.hpp"

#include <gtest/gtest.h>

namespace gantry::cli {
namespace {

Arguments parsed(std::vector<std::string> words) {
  std::vector<char*> argv;
  for (auto& w : words) argv.push_back(w.data());
  auto args = Arguments::parse({config_option()}, static_cast<int>(argv.size()), argv.data(), 1);
  EXPECT_TRUE(args) << args.error().message;
  return args ? args.value() : Arguments{};
}

TEST(MachineAxes, NamesComeFromTheConfigurationElseTheDefaults) {
  const std::vector<std::string> none;
  EXPECT_EQ(axis_label(0, none), "x");
  EXPECT_EQ(axis_label(5, none), "c");
  EXPECT_EQ(parse_axis("c", none), 5);
  EXPECT_EQ(parse_axis("3", none), 3);
  EXPECT_FALSE(parse_axis("w", none));

  auto xy = machine_axis_names(parsed(
      {"gantryctl", "--config", std::string(GANTRY_SOURCE_DIR) + "/examples/xy-table.toml"}));
  ASSERT_TRUE(xy) << xy.error().message;
  EXPECT_EQ(xy.value(), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(parse_axis("y", xy.value()), 1);
  EXPECT_FALSE(parse_axis("z", xy.value()));  // not this machine's
  EXPECT_FALSE(parse_axis("2", xy.value()));
  EXPECT_EQ(axis_label(2, xy.value()), "axis 2");

  const std::vector<std::string> xyzc = {"x", "y", "z", "c"};
  EXPECT_EQ(parse_axis("c", xyzc), 3);
  EXPECT_EQ(axis_label(3, xyzc), "c");

  auto missing = machine_axis_names(parsed({"gantryctl", "--config", "/nonexistent.toml"}));
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("/nonexistent.toml"), std::string::npos);
}

}  // namespace
}  // namespace gantry::cli
