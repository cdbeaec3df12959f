// core/gltf_file: tinygltf with checked file reads. A buffer URI naming a directory (the input
// the gltf_template fuzz target found: tinygltf's own reader sized the directory at 2^64 - 1
// bytes and the allocation aborted under ASan, threw std::bad_alloc otherwise) must fail with
// one line naming the file; a model with its buffers still loads; no reader may load glTF
// through tinygltf directly.
#include "core/gltf_file.h"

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

fs::path TestDir() {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_gltf_file_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

// A .gltf of one triangle whose 36-byte position buffer is at `uri`.
std::string TriangleGltf(const std::string& uri) {
  return R"({"asset": {"version": "2.0"}, "buffers": [{"byteLength": 36, "uri": ")" + uri +
         R"("}], "bufferViews": [{"buffer": 0, "byteLength": 36}], "accessors": [{"bufferView": 0,
         "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}],
         "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}]})";
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

TEST(GltfFile, ModelWithAnExternalBufferLoads) {
  const fs::path dir = TestDir();
  const float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::ofstream(dir / "triangle.bin", std::ios::binary)
      .write(reinterpret_cast<const char*>(xyz), sizeof(xyz));
  WriteText(dir / "triangle.gltf", TriangleGltf("triangle.bin"));
  tinygltf::Model model;
  std::string error;
  ASSERT_TRUE(LoadGltfFile((dir / "triangle.gltf").string(), &model, &error)) << error;
  ASSERT_EQ(model.buffers.size(), 1u);
  EXPECT_EQ(model.buffers[0].data.size(), sizeof(xyz));
}

TEST(GltfFile, BufferUriNamingADirectoryIsRefusedNamingTheFile) {
  const fs::path dir = TestDir();
  fs::create_directories(dir / "folder");
  const fs::path gltf = dir / "directory_buffer.gltf";
  WriteText(gltf, TriangleGltf("folder"));
  tinygltf::Model model;
  std::string error;
  EXPECT_FALSE(LoadGltfFile(gltf.string(), &model, &error));
  EXPECT_EQ(error.rfind(gltf.string() + ": not a readable glTF 2.0 file", 0), 0u) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}

TEST(GltfFile, MissingFilesAreNamed) {
  tinygltf::Model model;
  std::string error;
  const std::string absent = (TestDir() / "absent.glb").string();
  EXPECT_FALSE(LoadGltfFile(absent, &model, &error));
  EXPECT_EQ(error, absent + ": no such file");
}

// Every source file that loads glTF goes through core/gltf_file (LoadGltfFile): tinygltf's
// LoadASCIIFromFile or LoadBinaryFromFile anywhere else would read URIs unchecked.
TEST(GltfFile, NoReaderLoadsGltfDirectly) {
  const std::vector<std::string> bypassing = testing::SourcesMatching(
      MVCAP_TESTDATA_DIR, std::regex(R"(Load(ASCII|Binary)From(File|Memory|String))"),
      "gltf_file.cc");
  EXPECT_TRUE(bypassing.empty()) << "loads glTF without core/gltf_file: "
                                 << ::testing::PrintToString(bypassing);
}

}  // namespace
}  // namespace mvcap
