#include "texture/fusion_chunk.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/atomic_file.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

constexpr char kMagic[8] = {'M', 'V', 'C', 'A', 'P', 'T', 'C', '\0'};
constexpr uint32_t kVersion = 1;

uint64_t Fnv1a(const char* data, size_t size) {
  uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < size; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

template <typename T>
void Append(std::string* bytes, const T& value) {
  bytes->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

}  // namespace

bool WriteColourCorrections(const std::string& path, const std::vector<std::string>& cameras,
                            const std::vector<ColourCorrection>& corrections,
                            const ColourCorrectionSummary& summary, std::string* error) {
  if (cameras.size() != corrections.size())
    throw std::invalid_argument("WriteColourCorrections: one correction per camera");
  nlohmann::json gains = nlohmann::json::array(), offsets = nlohmann::json::array();
  for (const ColourCorrection& c : corrections) {
    gains.push_back({c.gain[0], c.gain[1], c.gain[2]});
    offsets.push_back({c.offset[0], c.offset[1], c.offset[2]});
  }
  const nlohmann::json j = {{"format", "mvcap-colour-corrections"},
                            {"version", 1},
                            {"cameras", cameras},
                            {"gain_bgr", gains},
                            {"offset_bgr", offsets},
                            {"points", summary.points},
                            {"rms_before_grey", summary.rms_before},
                            {"rms_after_grey", summary.rms_after}};
  return WriteFileAtomic(path, j.dump(2) + "\n", error);
}

bool ReadColourCorrections(const std::string& path, const std::vector<std::string>& cameras,
                           std::vector<ColourCorrection>* corrections,
                           ColourCorrectionSummary* summary, std::string* error) {
  std::ifstream in(path);
  const nlohmann::json j = in ? nlohmann::json::parse(in, nullptr, false) : nlohmann::json();
  if (!in || j.is_discarded() || j.value("format", "") != "mvcap-colour-corrections" ||
      j.value("version", 0) != 1) {
    *error = path + ": not an mvcap corrections.json (version 1)";
    return false;
  }
  try {
    if (j.at("cameras").get<std::vector<std::string>>() != cameras) {
      *error =
          path + ": made for other cameras than the " + std::to_string(cameras.size()) + " given";
      return false;
    }
    corrections->assign(cameras.size(), ColourCorrection());
    for (size_t k = 0; k < cameras.size(); ++k)
      for (int c = 0; c < 3; ++c) {
        (*corrections)[k].gain[c] = static_cast<float>(j.at("gain_bgr").at(k).at(c).get<double>());
        (*corrections)[k].offset[c] =
            static_cast<float>(j.at("offset_bgr").at(k).at(c).get<double>());
      }
    summary->points = j.at("points").get<int>();
    summary->rms_before = j.at("rms_before_grey").get<double>();
    summary->rms_after = j.at("rms_after_grey").get<double>();
  } catch (const nlohmann::json::exception&) {
    *error = path + ": a gain, offset or summary figure is missing";
    return false;
  }
  return true;
}

bool WriteFusionChunk(const std::string& path, const FusionChunk& chunk, std::string* error) {
  const size_t n = chunk.seen.size();
  if (chunk.colours.size() != chunk.frames.size())
    throw std::invalid_argument("WriteFusionChunk: one colour array per frame");
  std::string bytes(kMagic, sizeof(kMagic));
  Append(&bytes, kVersion);
  Append(&bytes, static_cast<uint32_t>(n));
  Append(&bytes, static_cast<uint32_t>(chunk.frames.size()));
  for (int f : chunk.frames) Append(&bytes, static_cast<int32_t>(f));
  bytes.append(reinterpret_cast<const char*>(chunk.seen.data()), n);
  for (const std::vector<cv::Vec4b>& frame : chunk.colours) {
    if (frame.size() != n)
      throw std::invalid_argument("WriteFusionChunk: a frame has the wrong number of texels");
    bytes.append(reinterpret_cast<const char*>(frame.data()), 4 * n);
  }
  Append(&bytes, Fnv1a(bytes.data(), bytes.size()));
  return WriteFileAtomic(path, bytes, error);
}

bool ReadFusionChunk(const std::string& path, int num_texels, FusionChunk* chunk,
                     std::string* error) {
  auto fail = [&](const std::string& why) {
    *error = path + ": " + why;
    return false;
  };
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail("cannot open the chunk's texel colours");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  constexpr size_t kHeader = sizeof(kMagic) + 12;
  if (bytes.size() < kHeader + 8 || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    return fail("not an mvcap colours.bin (no MVCAPTC header)");
  uint32_t version = 0, n = 0, m = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  std::memcpy(&n, bytes.data() + 12, 4);
  std::memcpy(&m, bytes.data() + 16, 4);
  if (version != kVersion)
    return fail("colours.bin version " + std::to_string(version) + ", this mvcap reads 1");
  uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  const size_t expected = kHeader + 4ull * m + n + 4ull * n * m + 8;
  if (bytes.size() != expected || Fnv1a(bytes.data(), bytes.size() - 8) != stored)
    return fail("colours.bin is truncated or corrupted (size or checksum)");
  if (static_cast<int>(n) != num_texels)
    return fail("colours.bin has " + std::to_string(n) + " texels, this atlas " +
                std::to_string(num_texels) + " (another atlas size or mesh)");
  const char* p = bytes.data() + kHeader;
  chunk->frames.resize(m);
  for (uint32_t k = 0; k < m; ++k, p += 4) {
    int32_t f;
    std::memcpy(&f, p, 4);
    chunk->frames[k] = f;
  }
  chunk->seen.assign(p, p + n);
  p += n;
  chunk->colours.assign(m, std::vector<cv::Vec4b>(n));
  for (uint32_t k = 0; k < m; ++k, p += 4ull * n)
    std::memcpy(static_cast<void*>(chunk->colours[k].data()), p, 4ull * n);
  return true;
}

}  // namespace mvcap
