// core/yaml_file: the pre-check in front of OpenCV's FileStorage. The inputs that made OpenCV
// 4.6's YAML parser loop forever (the first one found by the rig_easymocap fuzz target) are made
// here and must be refused with the file and line named; every file mvcap writes or ships must
// still open; no reader may open a YAML file with FileStorage directly.
#include "core/yaml_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "tests/support/source_scan.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

std::string Write(const std::string& name, const std::string& text) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_yaml_file_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// The fuzz input kept in fuzz/regressions/rig_easymocap/ (57 bytes): an indented first map
// (" cols: ]"), then a line at column 0 whose fourth character is '-'.
const std::string kFuzzHang =
    std::string("%YAML:1.\n  cols: ]\n\n--~-8<---\n%YAML:1.\nK_1: !!opec1+:ncv ");

TEST(YamlFile, FuzzInputThatHungOpenCvIsRefusedNamingTheLine) {
  ASSERT_EQ(kFuzzHang.size(), 57u);
  const std::string path = Write("hang.yml", kFuzzHang);
  cv::FileStorage fs;
  std::string error;
  EXPECT_FALSE(OpenYamlFile(path, &fs, &error));
  EXPECT_TRUE(Contains(error, path + ":2: ")) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}

// Each way a first collection ends before the end of the file, followed by a '-' line that is
// not "---" (the construct OpenCV 4.6 loops on), and the line each must be named at.
TEST(YamlFile, EveryEarlyEndOfTheFirstCollectionIsRefused) {
  const std::vector<std::pair<std::string, int>> cases = {
      {"%YAML:1.0\n s: 1\n--~-\n", 2},              // indented first map
      {"%YAML:1.0\n---\n a: 1\n--x-\n", 3},         // indented after "---"
      {"%YAML:1.0\na: 1\n...\n-x-\n", 3},           // "..." ends the document
      {"%YAML:1.0\n---\n{a: 1}\n--x-\n", 3},        // flow map
      {"%YAML:1.0\n---\n[1, 2]\n--x-\n", 3},        // flow sequence
      {"%YAML:1.0\n--- a: 1\n--x-\n", 2},           // content after "---" starts at column 4
      {"%YAML:1.0\n---\n!!map\n a: 1\n--x-\n", 3},  // a tag puts the first key on the next line
  };
  for (const auto& [text, line] : cases) {
    std::string error;
    EXPECT_FALSE(CheckYamlText(text, "x.yml", &error)) << text;
    EXPECT_TRUE(Contains(error, "x.yml:" + std::to_string(line) + ": ")) << text << " -> " << error;
  }
}

TEST(YamlFile, SecondDocumentsAreRefused) {
  std::string error;
  EXPECT_FALSE(CheckYamlText("%YAML:1.0\na: 1\n---\nb: 2\n", "d.yml", &error));
  EXPECT_TRUE(Contains(error, "d.yml:3: ")) << error;
  EXPECT_FALSE(CheckYamlText("%YAML:1.0\n---\n---\na: 1\n", "d.yml", &error));
  EXPECT_TRUE(Contains(error, "d.yml:3: ")) << error;
}

TEST(YamlFile, NotYamlSizeAndNulAreRefused) {
  std::string error;
  EXPECT_FALSE(CheckYamlText("{\"a\": 1}\n", "j.yml", &error));  // OpenCV would parse JSON
  EXPECT_TRUE(Contains(error, "j.yml:1: ")) << error;
  EXPECT_FALSE(CheckYamlText("<?xml version=\"1.0\"?>\n", "x.yml", &error));
  EXPECT_FALSE(CheckYamlText(std::string("%YAML:1.0\na: 1\nb: \0\n", 19), "n.yml", &error));
  EXPECT_TRUE(Contains(error, "n.yml:3: ")) << error;
  EXPECT_FALSE(CheckYamlText("%YAML:1.0\n# only a comment\n", "e.yml", &error));
  const std::string big = "%YAML:1.0\na: \"" + std::string(kMaxYamlFileBytes, 'x') + "\"\n";
  EXPECT_FALSE(CheckYamlText(big, "big.yml", &error));
  EXPECT_TRUE(Contains(error, "more than")) << error;
}

// What OpenCV writes (header, "---", block maps and sequences, opencv-matrix tags in values,
// comments, CRLF line ends, a byte-order mark) still opens and reads back.
TEST(YamlFile, FilesOpenCvWritesStillOpen) {
  const std::string path = Write("written.yml", "");
  {
    cv::FileStorage out(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    out << "names"
        << "["
        << "cam00"
        << "cam01"
        << "]";
    out << "K_cam00" << cv::Mat::eye(3, 3, CV_64F);
    out << "cameras"
        << "["
        << "{"
        << "name"
        << "cam00"
        << "size"
        << "[" << 640 << 480 << "]"
        << "}"
        << "]";
  }
  cv::FileStorage fs;
  std::string error;
  ASSERT_TRUE(OpenYamlFile(path, &fs, &error)) << error;
  EXPECT_EQ(static_cast<std::string>(fs["names"][1]), "cam01");
  EXPECT_EQ(cv::Mat(fs["K_cam00"].mat()).at<double>(2, 2), 1.0);
  EXPECT_EQ(static_cast<int>(fs["cameras"][0]["size"][1]), 480);

  const std::string crlf =
      "\xEF\xBB\xBF%YAML:1.0\r\n---\r\n# comment\r\n\r\na: 1 # tail\r\nb:\r\n   - x\r\n";
  cv::FileStorage fs2;
  ASSERT_TRUE(OpenYamlText(crlf, "crlf.yml", &fs2, &error)) << error;
  EXPECT_EQ(static_cast<int>(fs2["a"]), 1);
  EXPECT_EQ(static_cast<std::string>(fs2["b"][0]), "x");
}

TEST(YamlFile, HeaderLinesAreNotCounted) {
  std::string error;
  EXPECT_FALSE(CheckYamlText("%YAML:1.0\na: 1\n...\n", "p.yaml", &error, 1));
  EXPECT_TRUE(Contains(error, "p.yaml:2: ")) << error;
}

TEST(YamlFile, OpenCvParseErrorsAreOneLineNamingTheFile) {
  std::string error;
  cv::FileStorage fs;
  EXPECT_FALSE(OpenYamlText("%YAML:1.0\na: [1, 2\n", "bad.yml", &fs, &error));
  EXPECT_TRUE(Contains(error, "bad.yml: not a valid OpenCV YAML file")) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  EXPECT_FALSE(OpenYamlFile("/nonexistent/rig.yaml", &fs, &error));
  EXPECT_TRUE(Contains(error, "/nonexistent/rig.yaml: does not exist")) << error;
}

// Every source file that reads with cv::FileStorage goes through core/yaml_file (OpenYamlFile or
// OpenYamlText): a `FileStorage::READ` anywhere else would bypass the pre-check.
TEST(YamlFile, NoReaderOpensFileStorageDirectly) {
  const std::vector<std::string> bypassing = testing::SourcesMatching(
      MVCAP_TESTDATA_DIR, std::regex(R"(FileStorage::READ)"), "yaml_file.cc");
  EXPECT_TRUE(bypassing.empty()) << "opens FileStorage for reading without core/yaml_file: "
                                 << ::testing::PrintToString(bypassing);
}

}  // namespace
}  // namespace mvcap
