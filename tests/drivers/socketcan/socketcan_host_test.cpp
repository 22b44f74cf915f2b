// SocketCAN pieces that run on any host, CAN in the kernel or not: error-frame decoding, argument
// checks, and the error a kernel without CAN gives. The socket traffic itself is tested on vcan
// (tests/vcan), through user-mode Linux where the host kernel has no CAN.

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>

#include "gantry/can/bus_event_text.hpp"
#include "gantry/socketcan/error_frame.hpp"
#include "gantry/socketcan/socketcan_bus.hpp"

namespace gantry::can {
namespace {

BusEvent decode(std::uint32_t cls, std::uint8_t ctrl = 0, std::uint8_t prot = 0) {
  std::array<std::uint8_t, 8> data{};
  data[1] = ctrl;
  data[2] = prot;
  return decode_error_frame(CAN_ERR_FLAG | cls, data.data(), 123);
}

TEST(ErrorFrame, DecodesEachClass) {
  EXPECT_EQ(decode(CAN_ERR_BUSOFF).kind, BusEventKind::kBusOff);
  EXPECT_EQ(decode(CAN_ERR_RESTARTED).kind, BusEventKind::kRestarted);
  EXPECT_EQ(decode(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE).kind, BusEventKind::kErrorPassive);
  EXPECT_EQ(decode(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE).kind, BusEventKind::kErrorPassive);
  EXPECT_EQ(decode(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING).kind, BusEventKind::kErrorWarning);
  EXPECT_EQ(decode(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_WARNING).kind, BusEventKind::kErrorWarning);
  EXPECT_EQ(decode(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_OVERFLOW).kind, BusEventKind::kControllerProblem);
  EXPECT_EQ(decode(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE).kind, BusEventKind::kErrorActive);
  EXPECT_EQ(decode(CAN_ERR_TX_TIMEOUT).kind, BusEventKind::kTxTimeout);
  EXPECT_EQ(decode(CAN_ERR_ACK).kind, BusEventKind::kOther);
  EXPECT_EQ(decode(CAN_ERR_PROT | CAN_ERR_BUSERROR, 0, CAN_ERR_PROT_BIT).kind,
            BusEventKind::kOther);
}

TEST(ErrorFrame, MostSevereClassWinsAndDetailKeepsTheRawBits) {
  const BusEvent e = decode(CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_BUSERROR,
                            CAN_ERR_CRTL_TX_PASSIVE, CAN_ERR_PROT_FORM);
  EXPECT_EQ(e.kind, BusEventKind::kBusOff);
  EXPECT_EQ(e.detail & 0xFFFF, CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_BUSERROR);
  EXPECT_EQ((e.detail >> 16) & 0xFF, CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_EQ(e.detail >> 24, CAN_ERR_PROT_FORM);
  EXPECT_EQ(e.timestamp_ns, 123);
  EXPECT_STREQ(to_string(e.kind), "bus_off");
}

TEST(SocketCanBus, RejectsBadNames) {
  auto r = SocketCanBus::open("");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kBadInput);
  EXPECT_EQ(r.error().message, "CAN interface name '' is empty or longer than 15 characters");
  r = SocketCanBus::open("a_name_longer_than_ifnamsiz");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kBadInput);
  EXPECT_NE(r.error().message.find("a_name_longer_than_ifnamsiz"), std::string::npos);
}

// On a host without CAN the error must say so and point at docs/vcan.md; with CAN, a missing
// interface must be reported as such. Either way the message names the interface.
TEST(SocketCanBus, MissingCanOrInterfaceIsAClearError) {
  auto r = SocketCanBus::open("gantrynone0");
  ASSERT_FALSE(r);
  const int probe = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  const int probe_errno = errno;
  if (probe >= 0) ::close(probe);
  if (probe < 0 && probe_errno == EAFNOSUPPORT) {
    EXPECT_EQ(r.error().code, ErrorCode::kUnsupported);
    // errno's text is in the message (Error carries no errno of its own).
    EXPECT_NE(r.error().message.find(std::strerror(EAFNOSUPPORT)), std::string::npos)
        << r.error().message;
    EXPECT_NE(r.error().message.find("docs/vcan.md"), std::string::npos) << r.error().message;
  } else if (probe >= 0) {
    EXPECT_EQ(r.error().code, ErrorCode::kNotFound) << r.error().message;
  }
  EXPECT_NE(r.error().message.find("gantrynone0"), std::string::npos) << r.error().message;
  EXPECT_STRNE(to_string(r.error().code), "unknown");
}

}  // namespace
}  // namespace gantry::can
