// Bad inputs to every deform/ reader (BVH, TRC, PLY/OBJ meshes, MakeHuman OBJ import,
// markers.json), each made by the test: the reader returns false with one line naming the file,
// the element and (where the format has lines) the line, and never allocates for an implausible
// declared count.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "deform/bvh.h"
#include "deform/markers.h"
#include "deform/mesh_file_check.h"
#include "deform/mesh_io.h"
#include "deform/scan_import.h"
#include "deform/trc.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

std::string Write(const std::string& name, const std::string& text) {
  const fs::path dir =
      fs::temp_directory_path() / ("mvcap_reader_validation_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// ReadMesh's one-line error for a file it must refuse (a test failure when it reads the file).
std::string MeshRefusal(const std::string& path) {
  TriMesh mesh;
  std::string error;
  EXPECT_FALSE(ReadMesh(path, &mesh, &error)) << path;
  return error;
}

const char kBvhHierarchy[] =
    "HIERARCHY\nROOT hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation "
    "Xrotation Yrotation\n JOINT knee\n {\n  OFFSET 0 -40 0\n  CHANNELS 3 Zrotation Xrotation "
    "Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n}\nMOTION\n";

TEST(BvhValidation, ValidFileReads) {
  const std::string path =
      Write("ok.bvh", std::string(kBvhHierarchy) +
                          "Frames: 2\nFrame Time: 0.01\n0 0 0 0 0 0 0 0 0\n1 2 3 4 5 6 7 8 9\n");
  BvhMotion m;
  std::string error;
  ASSERT_TRUE(ReadBvh(path, &m, &error)) << error;
  EXPECT_EQ(m.num_frames(), 2);
}

TEST(BvhValidation, HugeFrameCountIsRefusedBeforeAllocating) {
  const std::string path =
      Write("huge.bvh", std::string(kBvhHierarchy) +
                            "Frames: 999999999\nFrame Time: 0.01\n0 0 0 0 0 0 0 0 0\n");
  BvhMotion m;
  std::string error;
  EXPECT_FALSE(ReadBvh(path, &m, &error));
  EXPECT_TRUE(Contains(error, path + ":")) << error;
  EXPECT_TRUE(Contains(error, "Frames: 999999999")) << error;
}

TEST(BvhValidation, FrameCountThatTheFileCannotHoldIsRefused) {
  // 5000 frames x 9 channels need at least 90000 bytes; the file has a few dozen after the count.
  const std::string path =
      Write("short.bvh",
            std::string(kBvhHierarchy) + "Frames: 5000\nFrame Time: 0.01\n0 0 0 0 0 0 0 0 0\n");
  BvhMotion m;
  std::string error;
  EXPECT_FALSE(ReadBvh(path, &m, &error));
  EXPECT_TRUE(Contains(error, "cannot fit")) << error;
}

TEST(BvhValidation, NonIntegerAndNonFiniteValuesAreRefused) {
  for (const char* bad : {"Frames: 1.5\nFrame Time: 0.01\n0 0 0 0 0 0 0 0 0\n",
                          "Frames: 1\nFrame Time: nan\n0 0 0 0 0 0 0 0 0\n",
                          "Frames: 1\nFrame Time: 0.01\n0 0 nan 0 0 0 0 0 0\n"}) {
    const std::string path = Write("bad.bvh", std::string(kBvhHierarchy) + bad);
    BvhMotion m;
    std::string error;
    EXPECT_FALSE(ReadBvh(path, &m, &error)) << bad;
    EXPECT_TRUE(Contains(error, path + ":")) << error;
  }
}

const char kTrcHeader[] =
    "PathFileType\t4\t(X/Y/Z)\tm.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumF"
    "rames\n";

TEST(TrcValidation, ImplausibleHeaderCountsAreNamed) {
  for (const char* values : {"60\t60\t2\t1e300\tmm\t60\t1\t2\n", "60\t60\t-3\t1\tmm\t60\t1\t2\n",
                             "nan\t60\t2\t1\tmm\t60\t1\t2\n"}) {
    const std::string path =
        Write("bad.trc", std::string(kTrcHeader) + values +
                             "Frame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n1\t0\t1\t2\t3\n");
    TrcData d;
    std::string error;
    EXPECT_FALSE(ReadTrc(path, TrcReadOptions(), &d, nullptr, &error)) << values;
    EXPECT_TRUE(Contains(error, path + ":3:")) << error;
  }
}

TEST(TrcValidation, MissingMarkersStayNanAndInfinityIsRefused) {
  const std::string head =
      std::string(kTrcHeader) + "60\t60\t1\t1\tmm\t60\t1\t1\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n";
  TrcData d;
  std::string error;
  ASSERT_TRUE(ReadTrc(Write("nan.trc", head + "1\t0\tnan\tnan\tnan\n"), TrcReadOptions(), &d,
                      nullptr, &error))
      << error;
  EXPECT_TRUE(std::isnan(d.positions[0](0, 0)));
  const std::string inf = Write("inf.trc", head + "1\t0\tinf\t1\t2\n");
  EXPECT_FALSE(ReadTrc(inf, TrcReadOptions(), &d, nullptr, &error));
  EXPECT_TRUE(Contains(error, inf + ":6:")) << error;
}

const char kPlyHeader[] =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float "
    "z\n"
    "element face 2\nproperty list uchar int vertex_indices\nend_header\n";

TEST(MeshValidation, ValidAsciiPlyReads) {
  const std::string path =
      Write("ok.ply", std::string(kPlyHeader) + "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 2 3\n");
  TriMesh mesh;
  std::string error;
  ASSERT_TRUE(ReadMesh(path, &mesh, &error)) << error;
  EXPECT_EQ(mesh.V.rows(), 4);
  EXPECT_EQ(mesh.F.rows(), 2);
}

TEST(MeshValidation, PlyFaceIndexPastTheVerticesIsRefusedNotDropped) {
  const std::string path = Write(
      "index.ply", std::string(kPlyHeader) + "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 2 7\n");
  std::string error = MeshRefusal(path);
  // The header has 9 lines; face 1 is line 15.
  EXPECT_TRUE(Contains(error, path + ":15: face 1 refers to vertex 7 but the file has 4 vertices"))
      << error;
}

TEST(MeshValidation, PlyHeaderOfTwoBillionVerticesIsRefusedBeforeAllocating) {
  const std::string path =
      Write("huge.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\nproperty float x\n"
            "property float y\nproperty float z\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n" +
                std::string(64, '\0'));
  std::string error = MeshRefusal(path);
  EXPECT_TRUE(Contains(error, "element vertex count '2000000000' is not in 0..100000000")) << error;
  // Within the limit but more than the file holds.
  const std::string path2 =
      Write("big.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 5000000\nproperty float x\n"
            "property float y\nproperty float z\nend_header\n" +
                std::string(64, '\0'));
  error = MeshRefusal(path2);
  EXPECT_TRUE(Contains(error, "5000000 vertex elements, more than the 64 bytes")) << error;
}

TEST(MeshValidation, HugeCoordinateIsNamedAsSuch) {
  const std::string path = Write(
      "far.ply", std::string(kPlyHeader) + "0 0 0\n1 0 0\n0 1e30 0\n0 0 1\n3 0 1 2\n3 0 2 3\n");
  std::string error = MeshRefusal(path);
  EXPECT_TRUE(Contains(error, path + ":12: vertex 2: coordinate y = 1e+30 is beyond")) << error;
  const std::string obj = Write("far.obj", "v 0 0 0\nv 1 0 0\nv 0 0 -1e30\nf 1 2 3\n");
  error = MeshRefusal(obj);
  EXPECT_TRUE(Contains(error, obj + ":3: vertex 2: coordinate z = -1e+30 is beyond")) << error;
}

TEST(MeshValidation, ObjFaceIndexPastTheVerticesIsRefused) {
  const std::string obj = Write("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 9\n");
  std::string error = MeshRefusal(obj);
  EXPECT_TRUE(Contains(error, obj + ":5: face 1 refers to vertex 9 but the file has 3 vertices"))
      << error;
  // The MakeHuman importer (helper groups) goes through the same check.
  const std::string helpers = Write(
      "helpers.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\ng body\nf 1 2 3\ng helper-x\nf 1 2 99999999999\n");
  TriMesh mesh;
  std::string note;
  EXPECT_FALSE(ReadScanBody(helpers, &mesh, &note, &error));
  EXPECT_TRUE(Contains(error, helpers + ":7: face 1 refers to vertex 99999999999")) << error;
}

TEST(MeshValidation, ObjForwardReferencesAndRelativeIndicesRead) {
  const std::string obj = Write("forward.obj", "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n");
  MeshFileFacts facts;
  std::string error;
  ASSERT_TRUE(CheckMeshFile(obj, &facts, &error)) << error;
  EXPECT_EQ(facts.vertices, 3);
  EXPECT_EQ(facts.faces, 2);
}

TEST(MeshValidation, TruncatedBinaryPlyIsRefused) {
  std::string body;
  const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  body.append(reinterpret_cast<const char*>(v), sizeof(v));
  body.push_back(3);
  const int idx[2] = {0, 1};  // the third index is missing
  body.append(reinterpret_cast<const char*>(idx), sizeof(idx));
  const std::string path =
      Write("cut.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
            "property float y\nproperty float z\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n" +
                body);
  std::string error = MeshRefusal(path);
  EXPECT_TRUE(Contains(error, path + ": face 0: file ends")) << error;
}

TEST(MeshValidation, MalformedFormatLineIsRefusedBeforeOpenMesh) {
  // Found by fuzz/mesh_ply: OpenMesh 9's PLY reader never returns on this header (it prints
  // "Unsupported keyword : format" forever).
  const std::string path = Write("format.ply",
                                 "ply\nformat binary_big_endian LLLL1.0\nelement vertex 1\n"
                                 "property double x\nend_header\n" +
                                     std::string(8, '\0'));
  std::string error = MeshRefusal(path);
  EXPECT_EQ(
      error,
      path + ":2: PLY format line 'format binary_big_endian LLLL1.0' is not 'format <type> 1.0'");
}

TEST(MeshValidation, PropertyWithoutANameIsRefusedBeforeOpenMesh) {
  // Found by fuzz/mesh_ply: OpenMesh 9's PLY reader never returns on "property double " just
  // before end_header.
  const std::string path = Write("unnamed.ply",
                                 "ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
                                 "property double x\nproperty double \nend_header\n" +
                                     std::string(16, '\0'));
  std::string error = MeshRefusal(path);
  EXPECT_EQ(error, path + ": PLY property without a name 'property double '");
}

TEST(MeshValidation, ElementCountThatIsNotDigitsIsRefused) {
  // Found by fuzz/mesh_ply: "element vertex \0\0..." passed as 0 and OpenMesh ran out of memory.
  const std::string path = Write(
      "nul.ply", std::string("ply\nformat ascii 1.0\nelement vertex \0\0\0\nend_header\n", 51));
  std::string error = MeshRefusal(path);
  EXPECT_NE(error.find(path + ":3: element vertex count"), std::string::npos) << error;
}

TEST(MeshValidation, FixtureAndSharedMeshesPassTheCheck) {
  // Valid files are read as before: the fixture bodies (binary PLY written by OpenMesh) and, when
  // present, MakeHuman's OBJ and a Blender-exported PLY from ../shared/data.
  std::vector<std::string> paths = {std::string(MVCAP_TESTDATA_DIR) + "/bodies/scan.ply",
                                    std::string(MVCAP_TESTDATA_DIR) + "/bodies/template.ply"};
  for (const char* rel :
       {"body/makehuman/base.obj", "video/blender_dev/hop_makehuman/gt/mesh/000000.ply"}) {
    const std::string p = std::string(MVCAP_SHARED_DATA_DIR) + "/" + rel;
    if (fs::exists(p)) paths.push_back(p);
  }
  for (const std::string& path : paths) {
    MeshFileFacts facts;
    std::string error;
    EXPECT_TRUE(CheckMeshFile(path, &facts, &error)) << error;
    TriMesh mesh;
    ASSERT_TRUE(ReadMesh(path, &mesh, &error)) << error;
    EXPECT_EQ(mesh.V.rows(), facts.vertices) << path;
  }
}

TEST(MarkersValidation, OutOfRangeIndicesAndWeightsAreNamed) {
  struct Case {
    const char* json;
    const char* message;
  };
  for (const Case& c :
       {Case{R"({"markers": [{"template": -1, "scan": 2}]})", "marker 0: \"template\" -1"},
        Case{R"({"markers": [{"template": 1, "scan": 99999999999}]})",
             "marker 0: \"scan\" 99999999999"},
        Case{R"({"markers": [{"template": 1, "scan": 2, "weight": -1}]})", "finite \"weight\" > 0"},
        Case{R"({"markers": [{"template": 1, "scan": 2, "weight": 1e999}]})", "not valid JSON"}}) {
    const std::string path = Write("markers.json", c.json);
    std::vector<MarkerPair> markers;
    std::string error;
    EXPECT_FALSE(ReadMarkers(path, &markers, &error)) << c.json;
    EXPECT_TRUE(Contains(error, path + ": ")) << error;
    EXPECT_TRUE(Contains(error, c.message)) << error;
  }
}

}  // namespace
}  // namespace mvcap
