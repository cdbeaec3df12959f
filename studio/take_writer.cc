#include "studio/take_writer.h"

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>

namespace fs = std::filesystem;

namespace mvcap {

void SyntheticTakeOptions::Check() const {
  if (!(fps > 0)) throw std::invalid_argument("SyntheticTakeOptions: fps must be positive");
  if (pixel_format != "bgr8" && pixel_format != "mono8")
    throw std::invalid_argument("SyntheticTakeOptions: pixel_format must be bgr8 or mono8");
  if (container == SyntheticVideo::kOpenCvAvi && pixel_format != "bgr8")
    throw std::invalid_argument("SyntheticTakeOptions: kOpenCvAvi writes bgr8 only");
  video.Check();
}

struct SyntheticTakeWriter::Impl {
  Take take;
  Rig rig;
  SyntheticTakeOptions options;
  std::vector<cv::VideoWriter> videos;             // kOpenCvAvi
  std::vector<std::unique_ptr<VideoWriter>> mkvs;  // kMkv
  std::string write_error;                         // the first failed frame write (kMkv)
  cv::Mat grey;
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
    tc.pixel_format = options.pixel_format;
    if (options.container == SyntheticVideo::kOpenCvAvi) {
      tc.video = cam.name + ".avi";
      const std::string path = (fs::path(dir) / tc.video).string();
      cv::VideoWriter vw(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                         options.fps, cv::Size(cam.image_width, cam.image_height), true);
      if (!vw.isOpened()) {
        *error = path + ": camera '" + cam.name + "': cannot open video for writing";
        return nullptr;
      }
      im.videos.push_back(std::move(vw));
    } else {
      tc.video = cam.name + ".mkv";
      const std::string path = (fs::path(dir) / tc.video).string();
      VideoWriterOptions vo = options.video;
      vo.fps = options.fps;
      vo.flush_every_frame = false;
      vo.bit_exact = true;
      std::string open_error;
      auto vw = VideoWriter::Open(path, cam.image_width, cam.image_height, tc.pixel_format, vo,
                                  &open_error);
      if (!vw) {
        *error = open_error + " (camera '" + cam.name + "')";
        return nullptr;
      }
      im.mkvs.push_back(std::move(vw));
    }
    im.take.cameras.push_back(tc);
  }
  return w;
}

void SyntheticTakeWriter::Add(const std::vector<cv::Mat>& images) {
  Impl& im = *impl_;
  if (images.size() != im.take.cameras.size())
    throw std::invalid_argument("SyntheticTakeWriter::Add: one image per camera expected");
  const int64_t timestamp_ns = std::llround(im.frames * 1e9 / im.options.fps);
  for (size_t i = 0; i < images.size(); ++i) {
    const Camera& cam = im.rig.cameras[i];
    if (images[i].type() != CV_8UC3 || images[i].cols != cam.image_width ||
        images[i].rows != cam.image_height)
      throw std::invalid_argument("SyntheticTakeWriter::Add: camera '" + cam.name +
                                  "': image must be BGR 8-bit of the camera's size");
    TakeCamera& tc = im.take.cameras[i];
    if (im.options.container == SyntheticVideo::kOpenCvAvi) {
      im.videos[i].write(images[i]);
    } else {
      const cv::Mat* frame = &images[i];
      if (tc.pixel_format == "mono8") {
        cv::cvtColor(images[i], im.grey, cv::COLOR_BGR2GRAY);
        frame = &im.grey;
      }
      std::string write_error;
      if (!im.mkvs[i]->Write(*frame, timestamp_ns, &write_error) && im.write_error.empty())
        im.write_error = write_error;
    }
    tc.timestamps_ns.push_back(timestamp_ns);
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
  cv::Mat plate = image;
  if (im.take.cameras.at(camera).pixel_format == "mono8" && image.channels() == 3)
    cv::cvtColor(image, plate, cv::COLOR_BGR2GRAY);
  if (!cv::imwrite(tmp.string(), plate)) {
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
  for (std::unique_ptr<VideoWriter>& v : im.mkvs) {
    std::string close_error;
    if (!v->Close(&close_error) && im.write_error.empty()) im.write_error = close_error;
  }
  if (!im.write_error.empty()) {
    *error = im.write_error;
    return false;
  }
  im.take.frame_count = im.frames;
  return WriteTakeMetadata(im.take, error);
}

}  // namespace mvcap
