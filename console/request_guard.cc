#include "console/request_guard.h"

#include <algorithm>

#include "console/access_token.h"

namespace mvcap {

int RequestGuard::Check(const std::string& host, const std::string& origin,
                        const std::string& fetch_site, const std::string& given_token) const {
  if (!hosts.empty() && std::find(hosts.begin(), hosts.end(), host) == hosts.end()) return 403;
  if (!origin.empty() && origin != "http://" + host) return 403;
  if (fetch_site == "cross-site" || fetch_site == "same-site") return 403;
  if (!TokenMatches(token, given_token)) return 401;
  return 0;
}

std::vector<std::string> RequestGuard::HostsFor(const std::string& address, int port) {
  if (address == "0.0.0.0" || address == "::") return {};
  const std::string p = ":" + std::to_string(port);
  std::vector<std::string> hosts = {address + p};
  if (address == "127.0.0.1" || address == "::1" || address == "localhost")
    for (const char* h : {"127.0.0.1", "localhost", "[::1]"}) hosts.push_back(h + p);
  return hosts;
}

}  // namespace mvcap
