#include "capture/take_reader.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace mvcap {

struct TakeReader::Impl {
  std::vector<cv::VideoCapture> videos;
};

TakeReader::~TakeReader() = default;

std::unique_ptr<TakeReader> TakeReader::Open(const Take& take, std::string* error) {
  std::unique_ptr<TakeReader> reader(new TakeReader());
  reader->take_ = take;
  reader->impl_ = std::make_unique<Impl>();
  for (size_t i = 0; i < take.cameras.size(); ++i) {
    cv::VideoCapture cap(take.VideoPath(static_cast<int>(i)), cv::CAP_FFMPEG);
    if (!cap.isOpened()) {
      *error = take.VideoPath(static_cast<int>(i)) + ": camera '" + take.cameras[i].name +
               "': cannot open video";
      return nullptr;
    }
    reader->impl_->videos.push_back(std::move(cap));
  }
  return reader;
}

bool TakeReader::Read(std::vector<cv::Mat>* images, std::string* error) {
  error->clear();
  if (next_frame_ >= take_.frame_count) return false;
  images->resize(take_.cameras.size());
  for (size_t i = 0; i < take_.cameras.size(); ++i) {
    if (!impl_->videos[i].read((*images)[i]) || (*images)[i].empty()) {
      *error = take_.VideoPath(static_cast<int>(i)) + ": camera '" + take_.cameras[i].name +
               "': cannot decode frame " + std::to_string(next_frame_);
      return false;
    }
  }
  ++next_frame_;
  return true;
}

bool TakeReader::Seek(int64_t frame, std::string* error) {
  if (frame < 0 || frame > take_.frame_count) {
    *error = take_.dir + ": frame " + std::to_string(frame) + " is outside the take (0.." +
             std::to_string(take_.frame_count) + ")";
    return false;
  }
  // Exact seeking is not reliable across codecs: re-open and skip by decoding.
  for (size_t i = 0; i < take_.cameras.size(); ++i) {
    cv::VideoCapture& cap = impl_->videos[i];
    cap.release();
    if (!cap.open(take_.VideoPath(static_cast<int>(i)), cv::CAP_FFMPEG)) {
      *error = take_.VideoPath(static_cast<int>(i)) + ": camera '" + take_.cameras[i].name +
               "': cannot re-open video";
      return false;
    }
    for (int64_t f = 0; f < frame; ++f) {
      if (!cap.grab()) {
        *error = take_.VideoPath(static_cast<int>(i)) + ": camera '" + take_.cameras[i].name +
                 "': cannot decode frame " + std::to_string(f);
        return false;
      }
    }
  }
  next_frame_ = frame;
  return true;
}

cv::Mat ReadBackground(const Take& take, int camera) {
  const std::string path = take.BackgroundPath(camera);
  if (path.empty()) return cv::Mat();
  return cv::imread(path, cv::IMREAD_COLOR);
}

}  // namespace mvcap
