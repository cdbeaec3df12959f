// The console's security rules against a real server on a free port: token, origin, host,
// served folders, loopback bind.
#include "console/console_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <ifaddrs.h>
#include <netinet/in.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace mvcap {
namespace {
namespace fs = std::filesystem;

class ConsoleServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("mvcap_console_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "served");
    std::ofstream(root_ / "served" / "take.json") << R"({"format": "mvcap-take"})";
    std::ofstream(root_ / "secret.txt") << "secret";
    ConsoleOptions options;
    options.port = 0;
    options.folders = {(root_ / "served").string()};
    std::string error;
    console_ = ConsoleServer::Create(options, nullptr, &error);
    ASSERT_TRUE(console_) << error;
    thread_ = std::thread([this] { console_->Serve(); });
    client_ = std::make_unique<httplib::Client>("127.0.0.1", console_->port());
    for (int i = 0; i < 100 && !client_->Get("/api/info"); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  void TearDown() override {
    console_->Stop();
    thread_.join();
    fs::remove_all(root_);
  }
  int Status(const std::string& path, const httplib::Headers& headers = {}) {
    auto res = client_->Get(path.c_str(), headers);
    return res ? res->status : -1;
  }
  std::string WithToken(const std::string& path) {
    return path + (path.find('?') == std::string::npos ? "?" : "&") + "token=" + console_->token();
  }
  fs::path root_;
  std::unique_ptr<ConsoleServer> console_;
  std::thread thread_;
  std::unique_ptr<httplib::Client> client_;
};

TEST_F(ConsoleServerTest, RefusesRequestsWithoutTheToken) {
  EXPECT_EQ(Status(WithToken("/")), 200);
  EXPECT_EQ(Status("/"), 401);
  EXPECT_EQ(Status("/?token=0123456789abcdef0123456789abcdef"), 401);
  EXPECT_EQ(Status("/api/info"), 401);
  EXPECT_EQ(Status("/files/0/take.json"), 401);
  EXPECT_EQ(Status("/assets/app.js"), 401);
  EXPECT_EQ(Status("/api/info", {{"X-Mvcap-Token", console_->token()}}), 200);
  EXPECT_EQ(Status("/api/info", {{"X-Mvcap-Token", "wrong"}}), 401);
}

TEST_F(ConsoleServerTest, RefusesOtherOrigins) {
  const std::string own = "http://127.0.0.1:" + std::to_string(console_->port());
  EXPECT_EQ(Status(WithToken("/api/info"), {{"Origin", own}}), 200);
  EXPECT_EQ(Status(WithToken("/api/info"), {{"Origin", "http://evil.example"}}), 403);
  EXPECT_EQ(Status(WithToken("/api/info"), {{"Origin", "http://127.0.0.1:1"}}), 403);
  EXPECT_EQ(Status(WithToken("/api/info"), {{"Sec-Fetch-Site", "cross-site"}}), 403);
  auto post = client_->Post(WithToken("/api/live/stop").c_str(),
                            {{"Origin", "http://evil.example"}}, "", "application/json");
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 403);
}

TEST_F(ConsoleServerTest, ServesOnlyFilesInsideTheStartedFolders) {
  auto res = client_->Get(WithToken("/files/0/take.json").c_str());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_NE(res->body.find("mvcap-take"), std::string::npos);
  client_->set_url_encode(false);
  EXPECT_EQ(Status(WithToken("/files/0/../secret.txt")), 404);
  EXPECT_EQ(Status(WithToken("/files/0/%2e%2e/secret.txt")), 404);
  EXPECT_EQ(Status(WithToken("/files/0/..%2fsecret.txt")), 404);
  EXPECT_EQ(Status(WithToken("/files/0//etc/passwd")), 404);
  EXPECT_EQ(Status(WithToken("/files/0/%2fetc%2fpasswd")), 404);
  EXPECT_EQ(Status(WithToken("/files/0/" + (root_ / "secret.txt").string())), 404);
  EXPECT_EQ(Status(WithToken("/files/1/take.json")), 404);
  EXPECT_EQ(Status(WithToken("/../../etc/passwd")), 404);
}

/// The listening sockets' local addresses for `port` from /proc/net/tcp and tcp6 (hex).
std::vector<std::string> ListeningAddresses(int port) {
  std::vector<std::string> found;
  char port_hex[8];
  std::snprintf(port_hex, sizeof(port_hex), "%04X", port);
  for (const char* table : {"/proc/net/tcp", "/proc/net/tcp6"}) {
    std::ifstream in(table);
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      std::string slot, local, remote, state;
      fields >> slot >> local >> remote >> state;
      const size_t colon = local.find(':');
      if (state == "0A" && local.substr(colon + 1) == port_hex)
        found.push_back(local.substr(0, colon));
    }
  }
  return found;
}

TEST_F(ConsoleServerTest, BindsToLoopbackOnlyByDefault) {
  EXPECT_EQ(ConsoleOptions().listen, "127.0.0.1");
  const std::vector<std::string> addresses = ListeningAddresses(console_->port());
  ASSERT_EQ(addresses.size(), 1u);
  EXPECT_EQ(addresses[0], "0100007F");  // 127.0.0.1, little-endian hex
  // Connecting through another address of this machine fails.
  ifaddrs* list = nullptr;
  ASSERT_EQ(getifaddrs(&list), 0);
  for (ifaddrs* a = list; a; a = a->ifa_next) {
    if (!a->ifa_addr || a->ifa_addr->sa_family != AF_INET) continue;
    char ip[INET_ADDRSTRLEN];
    inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(a->ifa_addr)->sin_addr, ip, sizeof(ip));
    if (std::string(ip).rfind("127.", 0) == 0) continue;
    httplib::Client other(ip, console_->port());
    other.set_connection_timeout(1);
    EXPECT_FALSE(other.Get("/")) << "reachable on " << ip;
  }
  freeifaddrs(list);
}

}  // namespace
}  // namespace mvcap
