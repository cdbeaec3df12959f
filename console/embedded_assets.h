#pragma once
/// The page's files, bundled at build time (console/web: npm ci, esbuild) and compiled into the
/// binary (console/embed_assets.cmake), so the console needs no network and no install path.

#include <cstddef>
#include <string>

namespace mvcap {

struct EmbeddedAsset {
  const char* path;       ///< URL path, "/index.html", "/assets/app.js", ...
  const char* mime_type;  ///< Content-Type
  const unsigned char* data;
  size_t size;  ///< bytes
};

/// The asset served at `path`, or nullptr.
const EmbeddedAsset* FindEmbeddedAsset(const std::string& path);

}  // namespace mvcap
