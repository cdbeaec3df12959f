#pragma once
/// Content hashes of files and folders for the pipeline's stage manifests: SHA-256 (FIPS 180-4),
/// as lowercase hex, so a manifest's hashes compare with `sha256sum`.

#include <cstdint>
#include <string>
#include <vector>

namespace mvcap {

/// SHA-256 of a byte string, 64 lowercase hex digits.
std::string Sha256Hex(const std::string& bytes);

/// SHA-256 of a file's contents. False (and `error` naming the file) when it cannot be read.
bool Sha256File(const std::string& path, std::string* hex, std::string* error);

/// One file of a hashed folder: its path relative to the folder ('/' separated), size in bytes
/// and SHA-256.
struct HashedFile {
  std::string path;
  uint64_t size = 0;
  std::string sha256;
};

/// Every regular file under `dir` (recursively, sorted by relative path; names starting with '.'
/// are skipped, so staging folders and temporaries never count) with its hash. A plain file
/// `dir` gives one entry with its file name. False with `error` when `dir` does not exist or a
/// file cannot be read.
bool HashTree(const std::string& dir, std::vector<HashedFile>* files, std::string* error);

/// One hash standing for a list of hashed files (their paths, sizes and hashes in order).
std::string DigestOf(const std::vector<HashedFile>& files);

}  // namespace mvcap
