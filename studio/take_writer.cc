#include "studio/take_writer.h"

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>

namespace fs = std::filesystem;

namespace mvcap {

void SyntheticTakeOptions::Check() const {
  if (!(fps > 0)) throw std::invalid_argument("SyntheticTakeOptions: fps must be positive");
}

struct SyntheticTakeWriter::Impl {
  Take take;
  Rig rig;
  SyntheticTakeOptions options;
  std::vector<cv::VideoWriter> videos;
  int64_t frames = 0;
};

SyntheticTakeWriter::~SyntheticTakeWriter() = default;

std::unique_ptr<SyntheticTakeWriter> SyntheticTakeWriter::Open(const std::string& dir,
                                                               const Rig& rig,
                                                               const SyntheticTakeOptions& options,
                                                               std::string* error) {
  options.Check();
  std::unique_ptr<SyntheticTakeWriter> w(new SyntheticTakeWriter());
  w->impl_ = std::make_unique<Impl>();
  Impl& im = *w->impl_;
  im.rig = rig;
  im.options = options;
  im.take.dir = dir;
  im.take.source = "synthetic-studio";
  im.take.clock = "synthetic";
  // A fixed creation time: fixtures must be reproducible bit-for-bit.
  im.take.created = "2026-01-01T00:00:00Z";
  for (const Camera& cam : rig.cameras) {
    TakeCamera tc;
    tc.name = cam.name;
    tc.width = cam.image_width;
    tc.height = cam.image_height;
    tc.fps = options.fps;
    tc.pixel_format = "bgr8";
    tc.video = cam.name + ".avi";
    const std::string path = (fs::path(dir) / tc.video).string();
    cv::VideoWriter vw(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                       options.fps, cv::Size(cam.image_width, cam.image_height), true);
    if (!vw.isOpened()) {
      *error = path + ": camera '" + cam.name + "': cannot open video for writing";
      return nullptr;
    }
    im.videos.push_back(std::move(vw));
    im.take.cameras.push_back(tc);
  }
  return w;
}

void SyntheticTakeWriter::Add(const std::vector<cv::Mat>& images) {
  Impl& im = *impl_;
  if (images.size() != im.videos.size())
    throw std::invalid_argument("SyntheticTakeWriter::Add: one image per camera expected");
  for (size_t i = 0; i < images.size(); ++i) {
    const Camera& cam = im.rig.cameras[i];
    if (images[i].type() != CV_8UC3 || images[i].cols != cam.image_width ||
        images[i].rows != cam.image_height)
      throw std::invalid_argument("SyntheticTakeWriter::Add: camera '" + cam.name +
                                  "': image must be BGR 8-bit of the camera's size");
    im.videos[i].write(images[i]);
    TakeCamera& tc = im.take.cameras[i];
    tc.timestamps_ns.push_back(std::llround(im.frames * 1e9 / im.options.fps));
    ++tc.frames;
  }
  ++im.frames;
}

bool SyntheticTakeWriter::SetBackground(int camera, const cv::Mat& image, std::string* error) {
  Impl& im = *impl_;
  const fs::path bg_dir = fs::path(im.take.dir) / "background";
  fs::create_directories(bg_dir);
  const std::string name = im.take.cameras.at(camera).name;
  const fs::path path = bg_dir / (name + ".png");
  const fs::path tmp = bg_dir / (name + ".tmp.png");
  if (!cv::imwrite(tmp.string(), image)) {
    *error = path.string() + ": cannot write clean plate";
    return false;
  }
  fs::rename(tmp, path);
  im.take.cameras.at(camera).background = (fs::path("background") / (name + ".png")).string();
  return true;
}

bool SyntheticTakeWriter::Finish(std::string* error) {
  Impl& im = *impl_;
  for (cv::VideoWriter& v : im.videos) v.release();
  im.take.frame_count = im.frames;
  return WriteTakeMetadata(im.take, error);
}

}  // namespace mvcap
