#pragma once
/// The console's access token: a random secret printed once in the start-up URL (as Jupyter
/// does); every request must carry it.

#include <string>

namespace mvcap {

/// 32 lowercase hex characters (128 bits) from std::random_device.
std::string NewAccessToken();

/// True when `given` equals `expected` (compared in constant time over `expected`'s length; an
/// empty `expected` matches nothing).
bool TokenMatches(const std::string& expected, const std::string& given);

}  // namespace mvcap
