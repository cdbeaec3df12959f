#include "capture/v4l2_format.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace mvcap {
namespace {
constexpr uint32_t Fourcc(char a, char b, char c, char d) {
  return uint32_t(uint8_t(a)) | uint32_t(uint8_t(b)) << 8 | uint32_t(uint8_t(c)) << 16 |
         uint32_t(uint8_t(d)) << 24;
}
constexpr uint32_t kMjpg = Fourcc('M', 'J', 'P', 'G');
constexpr uint32_t kJpeg = Fourcc('J', 'P', 'E', 'G');
constexpr uint32_t kYuyv = Fourcc('Y', 'U', 'Y', 'V');
constexpr uint32_t kGrey = Fourcc('G', 'R', 'E', 'Y');

int Preference(uint32_t fourcc) {
  if (fourcc == kMjpg) return 0;
  if (fourcc == kJpeg) return 1;
  if (fourcc == kYuyv) return 2;
  if (fourcc == kGrey) return 3;
  return 100;
}
}  // namespace

std::string FourccToString(uint32_t fourcc) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) s[i] = static_cast<char>((fourcc >> (8 * i)) & 0xff);
  return s;
}

uint32_t FourccFromString(const std::string& text) {
  if (text.size() != 4) return 0;
  return Fourcc(text[0], text[1], text[2], text[3]);
}

bool IsSupportedV4l2Fourcc(uint32_t fourcc) { return Preference(fourcc) < 100; }

std::optional<V4l2Mode> ChooseV4l2Mode(const std::vector<V4l2Mode>& available,
                                       const V4l2ModeRequest& request) {
  const uint32_t wanted = FourccFromString(request.fourcc);
  const V4l2Mode* best = nullptr;
  auto key = [&](const V4l2Mode& m) {
    struct Key {
      int format;
      long size;
      double rate;
      double fps;
    };
    return Key{wanted ? 0 : Preference(m.fourcc),
               std::labs(m.width - request.width) + std::labs(m.height - request.height),
               std::fabs(m.fps - request.fps), -m.fps};
  };
  for (const V4l2Mode& m : available) {
    if (!IsSupportedV4l2Fourcc(m.fourcc)) continue;
    if (wanted && m.fourcc != wanted) continue;
    if (!best) {
      best = &m;
      continue;
    }
    const auto a = key(m), b = key(*best);
    if (a.format != b.format ? a.format < b.format
        : a.size != b.size   ? a.size < b.size
        : a.rate != b.rate   ? a.rate < b.rate
                             : a.fps < b.fps)
      best = &m;
  }
  if (!best) return std::nullopt;
  return *best;
}

std::string V4l2ModeString(const V4l2Mode& mode) {
  char text[96];
  std::snprintf(text, sizeof(text), "%s %dx%d @ %.4g fps", FourccToString(mode.fourcc).c_str(),
                mode.width, mode.height, mode.fps);
  return text;
}

}  // namespace mvcap
