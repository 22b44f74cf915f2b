// Each injected fault has its effect, and the control channel's commands switch them.
#include "gantry/sim/network.hpp"
#include "sim_test_util.hpp"

namespace gantry::sim::test {
namespace {

TEST(FaultInjection, SilentSendsNothingButKeepsListening) {
  Bench b;
  ASSERT_EQ(b.write(0x1017, 0, 10, 2), 0u);
  b.nmt(0x01, b.id());
  b.take();
  b.drive.set_silent(true);
  b.run_ms(100);
  b.sync();
  b.receive(make_frame(0x605, {0x40, 0x00, 0x10, 0, 0, 0, 0, 0}));
  b.rpdo1(0x06, 0);
  b.sync();
  EXPECT_TRUE(b.take().empty());
  EXPECT_EQ(b.drive.state(), Cia402State::kReadyToSwitchOn) << "it still obeys";
  b.drive.set_silent(false);
  b.run_ms(10);
  b.sync();
  const auto frames = b.take();
  EXPECT_EQ(with_id(frames, 0x705).size(), 1u);
  EXPECT_EQ(with_id(frames, 0x185).size(), 1u);
}

TEST(FaultInjection, HeartbeatStoppedOnly) {
  Bench b;
  ASSERT_EQ(b.write(0x1017, 0, 10, 2), 0u);
  b.nmt(0x01, b.id());
  b.drive.set_heartbeat_stopped(true);
  b.take();
  b.run_ms(100);
  b.sync();
  const auto frames = b.take();
  EXPECT_TRUE(with_id(frames, 0x705).empty());
  EXPECT_EQ(with_id(frames, 0x185).size(), 1u);
  EXPECT_EQ(b.read(0x1000, 0).abort, 0u);
}

TEST(FaultInjection, RaisedFaultSendsEmcyWithTheCode) {
  Bench b;
  b.enable_csp_by_sdo();
  b.take();
  b.drive.inject_fault(0x2310, b.now, b.out);  // continuous over-current
  const auto emcy = with_id(b.take(), 0x085);
  ASSERT_EQ(emcy.size(), 1u);
  EXPECT_EQ(can::get_u16(&emcy[0].data[0]), 0x2310);
  EXPECT_EQ(emcy[0].data[2] & 0x01, 0x01);
  EXPECT_EQ(emcy[0].len, 8);
  b.run_ms(5);
  EXPECT_EQ(b.drive.state(), Cia402State::kFault);
  EXPECT_EQ(b.read(0x603F, 0).value, 0x2310);
  // The reset sends the "error reset" EMCY.
  b.take();
  ASSERT_EQ(b.write(0x6040, 0, 0x80, 2), 0u);
  const auto reset = with_id(b.take(), 0x085);
  ASSERT_EQ(reset.size(), 1u);
  EXPECT_EQ(can::get_u16(&reset[0].data[0]), 0x0000);
}

TEST(FaultInjection, SdoRepliesDelayed) {
  Bench b;
  b.drive.set_sdo_delay_ms(30);
  b.take();
  b.receive(make_frame(0x605, {0x40, 0x00, 0x10, 0, 0, 0, 0, 0}));
  EXPECT_TRUE(b.take().empty());
  b.run_ms(29);
  EXPECT_TRUE(b.take().empty());
  b.run_ms(1.2);
  const auto r = with_id(b.take(), 0x585);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].data[0], 0x43);
  EXPECT_EQ(can::get_u32(&r[0].data[4]), 0x00020192u);
}

TEST(FaultInjection, SdoAbortWithTheGivenCodeAndNoEffect) {
  Bench b;
  b.drive.set_sdo_abort(0x08000020);
  EXPECT_EQ(b.write(0x1017, 0, 100, 2), 0x08000020u);
  EXPECT_EQ(b.drive.dictionary().get(0x1017, 0), 0);
  EXPECT_EQ(b.read(0x1000, 0).abort, 0x08000020u);
  b.drive.set_sdo_abort(0);
  EXPECT_EQ(b.write(0x1017, 0, 100, 2), 0u);
}

TEST(FaultInjection, TpdosDropped) {
  Bench b;
  b.nmt(0x01, b.id());
  b.drive.set_tpdo_dropped(true);
  b.take();
  for (int i = 0; i < 5; ++i) b.sync();
  EXPECT_TRUE(with_id(b.take(), 0x185).empty());
  b.drive.set_tpdo_dropped(false);
  b.sync();
  EXPECT_EQ(with_id(b.take(), 0x185).size(), 1u);
}

class Control : public ::testing::Test {
 protected:
  Control() : net({bench_config(1), bench_config(2), bench_config(3)}) { net.start(0, out); }
  std::string run(const char* line) { return run_control_command(net, line, 0, out); }
  Network net;
  can::FrameVector out;
};

TEST_F(Control, CommandsSwitchTheInjections) {
  EXPECT_EQ(run("2 silent on").rfind("ok", 0), 0u);
  EXPECT_TRUE(net.find(2)->injected_faults().silent);
  EXPECT_FALSE(net.find(1)->injected_faults().silent);
  run("all heartbeat off");
  for (auto& d : net.drives()) EXPECT_TRUE(d->injected_faults().heartbeat_stopped);
  run("3 tpdo off");
  EXPECT_TRUE(net.find(3)->injected_faults().tpdo_dropped);
  run("3 tpdo on");
  EXPECT_FALSE(net.find(3)->injected_faults().tpdo_dropped);
  run("1 sdo-delay 250");
  EXPECT_EQ(net.find(1)->injected_faults().sdo_delay_ns, 250 * kMs);
  run("1 sdo-abort 0x06060000");
  EXPECT_EQ(net.find(1)->injected_faults().sdo_abort_code, 0x06060000u);
  run("1 sdo-abort off");
  EXPECT_EQ(net.find(1)->injected_faults().sdo_abort_code, 0u);
  out.frames.clear();
  run("2 silent off");
  run("2 fault 0x7500");
  EXPECT_EQ(net.find(2)->state(), Cia402State::kFaultReactionActive);
  ASSERT_EQ(with_id(out.frames, 0x082).size(), 1u);
  EXPECT_EQ(can::get_u16(&with_id(out.frames, 0x082)[0].data[0]), 0x7500);
  run("all clear");
  for (auto& d : net.drives()) EXPECT_FALSE(d->injected_faults().heartbeat_stopped);
  const std::string status = run("status");
  EXPECT_NE(status.find("node 2:"), std::string::npos);
  EXPECT_NE(status.find("error 0x7500"), std::string::npos);
}

TEST_F(Control, BadCommandsAreRefusedWithAReason) {
  for (const char* line :
       {"", "9 silent on", "x silent on", "1", "1 silent maybe", "1 frobnicate", "1 sdo-delay -3",
        "1 sdo-abort 0", "1 fault 0x12345", "1 clear now", "1 silent on extra"}) {
    EXPECT_EQ(run(line).rfind("error: ", 0), 0u) << "'" << line << "'";
  }
  for (auto& d : net.drives()) EXPECT_FALSE(d->injected_faults().silent);
}

TEST(NodeList, ParsesAndRejects) {
  auto nodes = parse_node_list("1,2,3");
  ASSERT_TRUE(nodes) << nodes.error().message;
  EXPECT_EQ(nodes.value(), (std::vector<std::uint8_t>{1, 2, 3}));
  nodes = parse_node_list("0x10,127");
  ASSERT_TRUE(nodes) << nodes.error().message;
  EXPECT_EQ(nodes.value(), (std::vector<std::uint8_t>{16, 127}));
  for (const char* bad : {"", "0", "128", "1,,2", "1,1", "a", "1,2,"}) {
    nodes = parse_node_list(bad);
    ASSERT_FALSE(nodes) << bad;
    EXPECT_EQ(nodes.error().code, ErrorCode::kBadInput) << bad;
    EXPECT_FALSE(nodes.error().message.empty());
  }
  EXPECT_EQ(parse_node_list("1,1").error().message, "node id 1 given twice");
  EXPECT_EQ(parse_node_list("1,128").error().message, "bad node id '128' (expected 1..127)");
}

}  // namespace
}  // namespace gantry::sim::test
