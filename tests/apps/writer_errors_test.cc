// Every writer that goes through a temporary name reports its own write error when that write
// fails, and leaves the previous file as it was. The failure is made by taking the temporary name
// with a folder that is not empty: the write cannot open it, and a cleanup that removed the
// temporary name with the throwing std::filesystem::remove used to replace the writer's error by
// "filesystem error: cannot remove ... tmp-PID: Directory not empty" (or escape as an exception).

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>

#include "calibration/board.h"
#include "calibration/board_detector.h"
#include "calibration/calibration_report.h"
#include "calibration/rig.h"
#include "calibration/rig_convert.h"
#include "core/atomic_file.h"
#include "deform/animation_io.h"
#include "deform/markers.h"
#include "deform/mesh_io.h"
#include "pipeline/manifest.h"
#include "tracking/track_io.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

const std::string kGood = "the previous, complete result\n";

fs::path Scratch(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_writer_errors_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string TemporaryKeepingExtension(const fs::path& path) {
  return TemporaryPathKeepingExtension(path.string());
}

/// Writes the good file at `name` in a fresh folder, takes `temporary(path)` with a folder that
/// holds a file, runs `write`, and checks: no exception, false, an error naming the output (not
/// the temporary name, and nothing about removing it), the good file unchanged.
void ExpectWriteErrorKept(const std::string& name,
                          const std::function<std::string(const fs::path&)>& temporary,
                          const std::function<bool(const std::string&, std::string*)>& write) {
  SCOPED_TRACE(name);
  const fs::path path = Scratch(name) / name;
  { std::ofstream(path, std::ios::binary) << kGood; }
  const fs::path blocker = temporary(path);
  fs::create_directories(blocker);
  { std::ofstream(blocker / "keep") << "x"; }

  std::string error;
  bool ok = true;
  EXPECT_NO_THROW(ok = write(path.string(), &error));
  EXPECT_FALSE(ok);
  EXPECT_EQ(error.rfind(path.string(), 0), 0u) << error;
  EXPECT_EQ(error.find("remove"), std::string::npos) << error;
  EXPECT_EQ(error.find(".tmp-"), std::string::npos) << error;
  EXPECT_EQ(ReadAll(path), kGood);
  EXPECT_TRUE(fs::exists(blocker / "keep"));
}

std::string PlainTemporary(const fs::path& path) { return TemporaryPathFor(path.string()); }

Rig OneCameraRig() {
  Camera c;
  c.name = "cam00";
  c.image_width = 640;
  c.image_height = 480;
  c.K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  Rig rig;
  rig.cameras.push_back(c);
  return rig;
}

TriMesh OneTriangle() {
  TriMesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  return m;
}

TEST(WriteFailure, FileAtomicKeepsItsError) {
  ExpectWriteErrorKept("bytes.bin", PlainTemporary, [](const std::string& p, std::string* e) {
    return WriteFileAtomic(p, "new", e);
  });
}

TEST(WriteFailure, RigFormatsKeepTheirError) {
  const Rig rig = OneCameraRig();
  ExpectWriteErrorKept("rig.yaml", PlainTemporary,
                       [&](const std::string& p, std::string* e) { return WriteRig(p, rig, e); });
  ExpectWriteErrorKept("camera_array.toml", PlainTemporary,
                       [&](const std::string& p, std::string* e) {
                         return WriteRigAs(p, RigFormat::kCameraArrayToml, rig, e);
                       });
}

TEST(WriteFailure, CalibrationOutputsKeepTheirError) {
  const Rig rig = OneCameraRig();
  ExpectWriteErrorKept("report.json", PlainTemporary, [&](const std::string& p, std::string* e) {
    return WriteCalibrationReport(p, rig, RigCalibrationSummary{}, e);
  });
  ExpectWriteErrorKept("rig.detections.json", PlainTemporary,
                       [](const std::string& p, std::string* e) {
                         return WriteDetections(p, Board{}, TakeDetections{}, e);
                       });
  ExpectWriteErrorKept("coverage.png", TemporaryKeepingExtension,
                       [](const std::string& p, std::string* e) {
                         return WriteImageAtomic(p, cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(9)), e);
                       });
}

TEST(WriteFailure, DeformOutputsKeepTheirError) {
  ExpectWriteErrorKept("anim.pc2", PlainTemporary, [](const std::string& p, std::string* e) {
    return WritePc2(p, {OneTriangle().V}, 0.0, 1.0, e);
  });
  ExpectWriteErrorKept("animate_report.json", PlainTemporary,
                       [](const std::string& p, std::string* e) {
                         return WriteAnimationReport(p, AnimationReport{}, e);
                       });
  ExpectWriteErrorKept("markers.json", PlainTemporary, [](const std::string& p, std::string* e) {
    return WriteMarkers(p, {{0, 1, 1.0}}, e);
  });
  ExpectWriteErrorKept(
      "mesh.ply", TemporaryKeepingExtension,
      [](const std::string& p, std::string* e) { return WriteMesh(p, OneTriangle(), e); });
}

TEST(WriteFailure, TrackAndBatchOutputsKeepTheirError) {
  ExpectWriteErrorKept("report.json", PlainTemporary, [](const std::string& p, std::string* e) {
    return WriteTrackReport(p, TrackReport{}, e);
  });
  ExpectWriteErrorKept("manifest.json", PlainTemporary, [](const std::string& p, std::string* e) {
    return WriteManifest(p, StageManifest{}, e);
  });
}

}  // namespace
}  // namespace mvcap
