// Byte transports (hil/transport.hpp): the termios pty transport end to end, the choice between
// pty and serial by path, and libserialport's clear errors for ports that are not there.
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "hil/open_transport.hpp"
#include "hil/pty_transport.hpp"
#include "hil/serial_transport.hpp"
#include "pty_pair.hpp"

namespace hc::hil {
namespace {

using namespace std::chrono_literals;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

TEST(PtyTransportTest, CarriesEveryByteValueUnchangedInBothDirections) {
  auto p = test::make_pty_pair();
  // Raw mode: no CR/LF translation, no echo, no XON/XOFF eaten, no signals on ^C.
  std::vector<uint8_t> all(256);
  for (int i = 0; i < 256; ++i) all[static_cast<size_t>(i)] = static_cast<uint8_t>(i);
  p.master->write(all);
  EXPECT_EQ(p.slave->read_bytes(256, 2000ms), all);
  p.slave->write(all);
  EXPECT_EQ(p.master->read_bytes(256, 2000ms), all);
  // Nothing was echoed back.
  uint8_t b = 0;
  EXPECT_EQ(p.master->read(&b, 1, 50ms), 0u);
}

TEST(PtyTransportTest, ReadTimesOutWithZeroBytes) {
  auto p = test::make_pty_pair();
  uint8_t buf[4];
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(p.slave->read(buf, sizeof buf, 100ms), 0u);
  // Waited (not returned at once); 90 ms allows for the clock's granularity.
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 90ms);
}

TEST(PtyTransportTest, ReadExactlyCollectsBytesArrivingInPieces) {
  auto p = test::make_pty_pair();
  p.master->write({1, 2, 3});
  p.master->write({4, 5});
  EXPECT_EQ(p.slave->read_bytes(5, 1000ms), (std::vector<uint8_t>{1, 2, 3, 4, 5}));
  // Asking for more than arrives returns what did arrive.
  p.master->write({6});
  EXPECT_EQ(p.slave->read_bytes(4, 100ms), (std::vector<uint8_t>{6}));
}

TEST(PtyTransportTest, FlushDiscardsUnreadInput) {
  auto p = test::make_pty_pair();
  p.master->write({9, 9, 9});
  std::this_thread::sleep_for(20ms);
  p.slave->flush();
  p.master->write({7});
  EXPECT_EQ(p.slave->read_bytes(1, 1000ms), (std::vector<uint8_t>{7}));
}

TEST(PtyTransportTest, TheOtherEndClosingIsReportedAsTransportClosed) {
  auto p = test::make_pty_pair();
  p.master->close();
  uint8_t b = 0;
  EXPECT_THROW(p.slave->read(&b, 1, 1000ms), TransportClosed);
  EXPECT_FALSE(p.master->is_open());
  EXPECT_THROW(p.master->write({1}), TransportClosed);
}

TEST(PtyTransportTest, OpensByPathAndDescribesItself) {
  auto p = test::make_pty_pair();
  PtyTransport t(p.slave_path);
  EXPECT_EQ(t.description(), "pty " + p.slave_path);
  t.write({42});
  EXPECT_EQ(p.master->read_bytes(1, 1000ms), (std::vector<uint8_t>{42}));
}

TEST(PtyTransportTest, RefusesMissingPathsNonTerminalsAndOddBaudRates) {
  EXPECT_NE(error_of([] { PtyTransport t("/nonexistent/pts/9"); }).find("cannot open"),
            std::string::npos);
  EXPECT_NE(error_of([] { PtyTransport t("/dev/null"); }).find("not a terminal"),
            std::string::npos);
  auto p = test::make_pty_pair();
  EXPECT_NE(error_of([&] { PtyTransport t(p.slave_path, 12345); }).find("unsupported baud"),
            std::string::npos);
}

TEST(OpenTransportTest, ChoosesThePtyTransportForPtysAndSerialForTheRest) {
  auto p = test::make_pty_pair();
  EXPECT_TRUE(is_pty_path(p.slave_path));
  EXPECT_EQ(transport_kind_for(p.slave_path), TransportKind::Pty);
  EXPECT_FALSE(is_pty_path("/dev/null"));
  EXPECT_EQ(transport_kind_for("/dev/ttyACM0"), TransportKind::Serial);
  auto t = open_transport(p.slave_path);
  EXPECT_EQ(t->description(), "pty " + p.slave_path);
  t->write({5});
  EXPECT_EQ(p.master->read_bytes(1, 1000ms), (std::vector<uint8_t>{5}));
}

TEST(SerialTransportTest, MissingPortIsAClearError) {
  const std::string e = error_of([] { SerialTransport t("/dev/ttyHC_no_such_port"); });
  EXPECT_NE(e.find("/dev/ttyHC_no_such_port"), std::string::npos) << e;
  EXPECT_NE(e.find("hypercube ports"), std::string::npos) << e;
}

TEST(SerialTransportTest, APtyIsRefusedWithAPointerToThePtyTransport) {
  auto p = test::make_pty_pair();
  const std::string e = error_of([&] { SerialTransport t(p.slave_path); });
  EXPECT_NE(e.find("pty transport"), std::string::npos) << e;
}

TEST(SerialTransportTest, ListedPortsHaveNamesAndKnownMegaIdsAreRecognised) {
  for (const auto& port : list_serial_ports()) {
    EXPECT_FALSE(port.name.empty());
    EXPECT_FALSE(is_pty_path(port.name)) << port.name;
  }
  EXPECT_EQ(known_board_for(0x2341, 0x0042), "Arduino Mega 2560 R3");
  EXPECT_EQ(known_board_for(0x1234, 0x5678), "");
}

}  // namespace
}  // namespace hc::hil
