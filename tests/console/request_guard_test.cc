#include "console/request_guard.h"

#include <gtest/gtest.h>

#include "console/access_token.h"

namespace mvcap {
namespace {

TEST(AccessToken, IsRandomHex) {
  const std::string a = NewAccessToken(), b = NewAccessToken();
  EXPECT_EQ(a.size(), 32u);
  EXPECT_EQ(a.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_NE(a, b);
  EXPECT_TRUE(TokenMatches(a, a));
  EXPECT_FALSE(TokenMatches(a, b));
  EXPECT_FALSE(TokenMatches(a, a.substr(1)));
  EXPECT_FALSE(TokenMatches("", ""));
}

TEST(RequestGuard, ChecksTokenOriginAndHost) {
  RequestGuard guard;
  guard.token = "0123456789abcdef0123456789abcdef";
  guard.hosts = RequestGuard::HostsFor("127.0.0.1", 8470);
  EXPECT_EQ(guard.Check("127.0.0.1:8470", "", "", guard.token), 0);
  EXPECT_EQ(guard.Check("localhost:8470", "http://localhost:8470", "same-origin", guard.token), 0);
  EXPECT_EQ(guard.Check("127.0.0.1:8470", "", "", ""), 401);
  EXPECT_EQ(guard.Check("127.0.0.1:8470", "", "", "wrong"), 401);
  EXPECT_EQ(guard.Check("127.0.0.1:8470", "http://evil.example", "", guard.token), 403);
  EXPECT_EQ(guard.Check("127.0.0.1:8470", "null", "", guard.token), 403);
  EXPECT_EQ(guard.Check("127.0.0.1:8470", "", "cross-site", guard.token), 403);
  EXPECT_EQ(guard.Check("evil.example:8470", "", "", guard.token), 403);  // DNS rebinding
}

TEST(RequestGuard, WildcardListenAcceptsAnyHostButNotOtherOrigins) {
  RequestGuard guard;
  guard.token = NewAccessToken();
  guard.hosts = RequestGuard::HostsFor("0.0.0.0", 8470);
  EXPECT_EQ(guard.Check("10.0.0.5:8470", "", "", guard.token), 0);
  EXPECT_EQ(guard.Check("10.0.0.5:8470", "http://10.0.0.5:8470", "", guard.token), 0);
  EXPECT_EQ(guard.Check("10.0.0.5:8470", "http://other:8470", "", guard.token), 403);
  EXPECT_EQ(guard.Check("10.0.0.5:8470", "", "", ""), 401);
}

}  // namespace
}  // namespace mvcap
