#include "console/served_folders.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace mvcap {
namespace {
namespace fs = std::filesystem;

class ServedFoldersTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("mvcap_served_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "served" / "sub");
    fs::create_directories(root_ / "outside");
    std::ofstream(root_ / "served" / "sub" / "a.json") << "{}";
    std::ofstream(root_ / "outside" / "secret.txt") << "secret";
    fs::create_symlink(root_ / "outside" / "secret.txt", root_ / "served" / "link.txt");
    ASSERT_EQ(folders_.Add((root_ / "served").string(), nullptr), 0);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
  ServedFolders folders_;
};

TEST_F(ServedFoldersTest, ResolvesFilesInside) {
  const auto path = folders_.Resolve(0, "sub/a.json");
  ASSERT_TRUE(path);
  EXPECT_EQ(fs::path(*path), fs::canonical(root_ / "served" / "sub" / "a.json"));
}

TEST_F(ServedFoldersTest, RefusesEverythingOutside) {
  EXPECT_FALSE(folders_.Resolve(0, "../outside/secret.txt"));
  EXPECT_FALSE(folders_.Resolve(0, "sub/../../outside/secret.txt"));
  EXPECT_FALSE(folders_.Resolve(0, (root_ / "outside" / "secret.txt").string()));
  EXPECT_FALSE(folders_.Resolve(0, "/etc/passwd"));
  EXPECT_FALSE(folders_.Resolve(0, "link.txt"));  // a symbolic link pointing out
  EXPECT_FALSE(folders_.Resolve(0, "sub"));       // a folder, not a file
  EXPECT_FALSE(folders_.Resolve(0, ""));
  EXPECT_FALSE(folders_.Resolve(1, "sub/a.json"));  // no such folder index
  EXPECT_FALSE(folders_.Resolve(-1, "sub/a.json"));
}

TEST_F(ServedFoldersTest, RefusesAMissingFolder) {
  std::string error;
  EXPECT_EQ(folders_.Add((root_ / "nope").string(), &error), -1);
  EXPECT_NE(error.find("nope"), std::string::npos);
}

}  // namespace
}  // namespace mvcap
