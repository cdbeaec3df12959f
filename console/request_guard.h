#pragma once
/// Who may talk to the console: requests carry the access token, come from the console's own
/// origin, and name the console's own host (so a page elsewhere, or a DNS name rebound to
/// 127.0.0.1, cannot drive it).

#include <string>
#include <vector>

namespace mvcap {

struct RequestGuard {
  std::string token;  ///< the access token (console/access_token.h)
  /// Host header values accepted ("127.0.0.1:8470", "localhost:8470", ...); empty: any.
  std::vector<std::string> hosts;

  /// The HTTP status a request gets before routing: 0 when it may proceed, 403 when its Host is
  /// not one of `hosts`, its Origin is present and is not "http://" + its Host, or the browser
  /// says it is cross-site (Sec-Fetch-Site "cross-site" or "same-site"), 401 when `given_token`
  /// does not match. Empty strings stand for absent headers.
  int Check(const std::string& host, const std::string& origin, const std::string& fetch_site,
            const std::string& given_token) const;

  /// The Host values for a server listening on `address`:`port`: the address itself, and for a
  /// loopback address also 127.0.0.1, localhost and [::1]; none (any Host) for a wildcard
  /// address (0.0.0.0, ::), whose names are not known; the token and Origin checks remain.
  static std::vector<std::string> HostsFor(const std::string& address, int port);
};

}  // namespace mvcap
