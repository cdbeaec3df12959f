// Command-line source settings: the camera spec kinds and the GigE Vision receive path of
// `mvcap capture --gige-socket`.
#include "capture/source_spec.h"

#include <gtest/gtest.h>

namespace mvcap {
namespace {

TEST(ParseGigeSocket, PacketAndUdpChooseTheReceivePath) {
  bool packet_socket = false;
  std::string error;
  ASSERT_TRUE(ParseGigeSocket("packet", &packet_socket, &error)) << error;
  EXPECT_TRUE(packet_socket);
  ASSERT_TRUE(ParseGigeSocket("udp", &packet_socket, &error)) << error;
  EXPECT_FALSE(packet_socket);
}

TEST(ParseGigeSocket, OtherValuesAreRefusedAndNamed) {
  for (const std::string text : {"", "tcp", "UDP", "packet ", "udp4"}) {
    bool packet_socket = true;
    std::string error;
    EXPECT_FALSE(ParseGigeSocket(text, &packet_socket, &error)) << "'" << text << "'";
    EXPECT_TRUE(packet_socket) << "changed by '" << text << "'";
    EXPECT_NE(error.find("'" + text + "'"), std::string::npos) << error;
    EXPECT_NE(error.find("packet or udp"), std::string::npos) << error;
  }
}

TEST(SourceSettings, DefaultReceivePathIsAravisPacketSocket) {
  EXPECT_TRUE(SourceSettings{}.packet_socket);
}

TEST(ParseSourceSpec, KindsAndAddressesAreSplitAtTheFirstColon) {
  std::string kind, address, error;
  ASSERT_TRUE(ParseSourceSpec("aravis:127.0.0.2", &kind, &address, &error)) << error;
  EXPECT_EQ(kind, "aravis");
  EXPECT_EQ(address, "127.0.0.2");
  ASSERT_TRUE(ParseSourceSpec("take:/a:b", &kind, &address, &error)) << error;
  EXPECT_EQ(kind, "take");
  EXPECT_EQ(address, "/a:b");
  EXPECT_FALSE(ParseSourceSpec("gige:1", &kind, &address, &error));
  EXPECT_NE(error.find("unknown kind 'gige'"), std::string::npos) << error;
  EXPECT_FALSE(ParseSourceSpec("aravis:", &kind, &address, &error));
}

}  // namespace
}  // namespace mvcap
