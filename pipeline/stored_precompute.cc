#include "pipeline/stored_precompute.h"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "core/atomic_file.h"
#include "pipeline/content_hash.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

constexpr char kMagic[8] = {'M', 'V', 'C', 'A', 'P', 'H', 'B', '\0'};
constexpr size_t kHashChars = 64;
// magic, version, reserved, key, rows, columns.
constexpr size_t kHeaderBytes = sizeof(kMagic) + 4 + 4 + kHashChars + 8 + 8;

template <typename T>
void Append(std::string* bytes, const T& value) {
  bytes->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

void AppendRaw(std::string* bytes, const void* data, size_t size) {
  bytes->append(static_cast<const char*>(data), size);
}

template <typename T>
T ReadAt(const std::string& bytes, size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));
  return value;
}

}  // namespace

std::string HarmonicBasisKey(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3i& scan_F,
                             const std::vector<int>& scan_markers,
                             const std::vector<int>& rotation_regions) {
  std::string bytes = "mvcap harmonic basis inputs";
  Append(&bytes, static_cast<uint32_t>(kStoredPrecomputeVersion));
  Append(&bytes, static_cast<int64_t>(scan_V.rows()));
  Append(&bytes, static_cast<int64_t>(scan_F.rows()));
  Append(&bytes, static_cast<int64_t>(scan_markers.size()));
  AppendRaw(&bytes, scan_V.data(), sizeof(double) * static_cast<size_t>(scan_V.size()));
  AppendRaw(&bytes, scan_F.data(), sizeof(int) * static_cast<size_t>(scan_F.size()));
  AppendRaw(&bytes, scan_markers.data(), sizeof(int) * scan_markers.size());
  if (!rotation_regions.empty()) {
    bytes += "rotation regions";
    AppendRaw(&bytes, rotation_regions.data(), sizeof(int) * rotation_regions.size());
  }
  return Sha256Hex(bytes);
}

bool WriteStoredHarmonicBasis(const std::string& path, const std::string& key,
                              const Eigen::MatrixXd& basis, std::string* error) {
  if (key.size() != kHashChars)
    throw std::invalid_argument("WriteStoredHarmonicBasis: key is not a SHA-256 hex");
  std::string bytes(kMagic, sizeof(kMagic));
  Append(&bytes, static_cast<uint32_t>(kStoredPrecomputeVersion));
  Append(&bytes, static_cast<uint32_t>(0));
  bytes += key;
  Append(&bytes, static_cast<int64_t>(basis.rows()));
  Append(&bytes, static_cast<int64_t>(basis.cols()));
  AppendRaw(&bytes, basis.data(), sizeof(double) * static_cast<size_t>(basis.size()));
  bytes += Sha256Hex(bytes);
  return WriteFileAtomic(path, bytes, error);  // the error names the path
}

bool ReadStoredHarmonicBasis(const std::string& path, const std::string& key,
                             Eigen::MatrixXd* basis, std::string* error) {
  auto fail = [&](const std::string& why) {
    *error = path + ": " + why;
    return false;
  };
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail("cannot open the stored precompute");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < kHeaderBytes + kHashChars ||
      std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    return fail("not an mvcap stored precompute (no MVCAPHB header)");
  const uint32_t version = ReadAt<uint32_t>(bytes, sizeof(kMagic));
  if (version != kStoredPrecomputeVersion)
    return fail("stored precompute format version " + std::to_string(version) +
                ", this mvcap reads version " + std::to_string(kStoredPrecomputeVersion) +
                " (run the precompute again)");
  const size_t body = bytes.size() - kHashChars;
  if (Sha256Hex(bytes.substr(0, body)) != bytes.substr(body))
    return fail("stored precompute is truncated or corrupted (its content hash does not match)");
  if (bytes.compare(sizeof(kMagic) + 8, kHashChars, key) != 0)
    return fail("stale stored precompute: made for another scan or other markers (inputs hash " +
                bytes.substr(sizeof(kMagic) + 8, 12) + "..., expected " + key.substr(0, 12) +
                "...)");
  const int64_t rows = ReadAt<int64_t>(bytes, kHeaderBytes - 16);
  const int64_t cols = ReadAt<int64_t>(bytes, kHeaderBytes - 8);
  if (rows < 0 || cols < 0 ||
      body - kHeaderBytes != sizeof(double) * static_cast<uint64_t>(rows * cols))
    return fail("stored precompute size does not match its " + std::to_string(rows) + " x " +
                std::to_string(cols) + " basis");
  basis->resize(rows, cols);
  std::memcpy(basis->data(), bytes.data() + kHeaderBytes, body - kHeaderBytes);
  return true;
}

}  // namespace mvcap
