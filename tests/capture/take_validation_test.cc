// Bad values in take.json and in both timestamp files, each made by the test: the readers return
// false with one line naming the file, the camera, the field and (CSV) the line.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "capture/take.h"
#include "capture/timestamps_csv.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

std::string WriteJson(const std::string& text) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_take_validation_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "take.json").string();
  std::ofstream(path) << text;
  return path;
}

std::string TakeJson(const std::string& camera_fields, const std::string& frame_count = "120") {
  return R"({"format": "mvcap-take", "frame_count": )" + frame_count +
         R"(, "cameras": [{"name": "cam00", "width": 480, "height": 360, "fps": 25, "video": "cam00.avi", "frames": 120},
                          {"name": "cam01", "width": 480, "height": 360, "video": "cam01.avi", )" +
         camera_fields + "}]}";
}

TEST(TakeJsonValidation, ValidFileReads) {
  Take take;
  std::string error;
  ASSERT_TRUE(ReadTakeJson(WriteJson(TakeJson(R"("fps": 25, "frames": 120)")), &take, &error))
      << error;
  EXPECT_EQ(take.cameras.size(), 2u);
  EXPECT_EQ(take.cameras[1].frames, 120);
}

TEST(TakeJsonValidation, NegativeOrHugeCountsNameTheCameraAndField) {
  struct Case {
    std::string fields, frame_count, message;
  };
  for (const Case& c :
       {Case{R"("fps": 25, "frames": -5)", "120",
             "camera 'cam01': 'frames' -5 is not in 0..100000000"},
        Case{R"("fps": 25, "dropped": -1)", "120",
             "camera 'cam01': 'dropped' -1 is not in 0..100000000"},
        Case{R"("fps": 25, "frames": 1e300)", "120", "camera 'cam01': 'frames' is not an integer"},
        Case{R"("fps": 25)", "99999999999", "'frame_count' 99999999999 is not in -1..100000000"},
        Case{R"("fps": 0)", "120", "camera 'cam01': 'fps' 0.000000 is not a frame rate"},
        Case{R"("fps": 1e308)", "120", "camera 'cam01': 'fps'"}}) {
    const std::string path = WriteJson(TakeJson(c.fields, c.frame_count));
    Take take;
    std::string error;
    EXPECT_FALSE(ReadTakeJson(path, &take, &error)) << c.fields;
    EXPECT_EQ(error.rfind(path + ": ", 0), 0u) << error;
    EXPECT_NE(error.find(c.message), std::string::npos) << error;
  }
  // Width 2^32 + 1 is refused, not wrapped to 1.
  const std::string path = WriteJson(
      R"({"frame_count": 1, "cameras": [{"name": "a", "width": 4294967297, "height": 2, "fps": 25, "video": "a.avi"}]})");
  Take take;
  std::string error;
  EXPECT_FALSE(ReadTakeJson(path, &take, &error));
  EXPECT_NE(error.find("camera 'a': 'width' 4294967297 is not in 1..65536"), std::string::npos)
      << error;
}

TEST(TimestampsValidation, NegativeTimeAndOutOfOrderFramesNameTheLine) {
  std::vector<int64_t> t;
  std::string error;
  std::istringstream negative("frame,timestamp_ns\n0,100\n1,-5\n");
  EXPECT_FALSE(ReadTimestampsCsv(negative, "ts/cam00.csv", "cam00", &t, &error));
  EXPECT_EQ(error, "ts/cam00.csv:3: negative timestamp_ns -5");
  t.clear();
  std::istringstream skipped("frame,timestamp_ns\n0,100\n2,200\n");
  EXPECT_FALSE(ReadTimestampsCsv(skipped, "ts/cam00.csv", "cam00", &t, &error));
  EXPECT_EQ(error, "ts/cam00.csv:3: frame 2 where 1 was expected");
}

TEST(TimestampsValidation, CaliscopeNanTimeIsRefusedInBothLayouts) {
  for (const std::string header :
       {"sync_index,cam_id,frame_index,frame_time", "sync_index,cam_id,frame_time"}) {
    const bool with_index = header.find("frame_index") != std::string::npos;
    std::string rows = header + "\n";
    for (int f = 0; f < 3; ++f)
      rows += std::to_string(f) + ",0," + (with_index ? std::to_string(f) + "," : "") +
              (f == 2 ? "nan" : std::to_string(0.04 * f)) + "\n";
    std::vector<TakeCamera> cameras(1);
    cameras[0].name = "cam_0";
    cameras[0].frames = 3;
    std::istringstream in(rows);
    bool found = false;
    std::string layout, error;
    EXPECT_FALSE(ReadCaliscopeTimestamps(in, "timestamps.csv", &cameras, &found, &layout, &error))
        << header;
    EXPECT_EQ(error, "timestamps.csv:4: frame_time nan is not a time in seconds (finite, >= 0)");
  }
}

TEST(TimestampsValidation, CaliscopeHeaderWithoutACameraColumnIsRefused) {
  // Found by fuzz/timestamps_csv: a header that starts like caliscope's but whose cam_id column
  // is another name made the reader index column -1.
  std::istringstream in(std::string("sync_index,cam_id\0\0,frame_time\n0,0,10.0\n", 40));
  std::vector<TakeCamera> cameras(1);
  cameras[0].name = "cam_0";
  cameras[0].frames = 1;
  bool found = false;
  std::string layout, error;
  EXPECT_FALSE(ReadCaliscopeTimestamps(in, "timestamps.csv", &cameras, &found, &layout, &error));
  EXPECT_NE(error.find("timestamps.csv: caliscope header"), std::string::npos) << error;
  EXPECT_NE(error.find("lacks a cam_id column"), std::string::npos) << error;
  EXPECT_FALSE(found);
}

TEST(TimestampsValidation, CaliscopeValidFileReads) {
  std::istringstream in(
      "sync_index,cam_id,frame_index,frame_time\n0,0,0,1.5\n0,1,0,1.51\n1,0,1,1.54\n1,1,1,1.55\n");
  std::vector<TakeCamera> cameras(2);
  cameras[0].name = "cam_0", cameras[1].name = "cam_1";
  cameras[0].frames = cameras[1].frames = 2;
  bool found = false;
  std::string layout, error;
  ASSERT_TRUE(ReadCaliscopeTimestamps(in, "timestamps.csv", &cameras, &found, &layout, &error))
      << error;
  EXPECT_TRUE(found);
  EXPECT_EQ(cameras[1].timestamps_ns[1], 1550000000);
  EXPECT_EQ(layout, "caliscope sync_index,cam_id,frame_index,frame_time");
}

}  // namespace
}  // namespace mvcap
