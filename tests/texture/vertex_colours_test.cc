// Per-vertex colours from an atlas and the PLY that carries them (mvcap texture --vertex-colours).

#include "texture/vertex_colours.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "deform/mesh_io.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

/// A unit square of two triangles in two charts: chart 0 (vertices 0, 1, 2) in the atlas's left
/// half, chart 1 (vertices 0, 2, 3) in its right half.
struct Square {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  Atlas atlas;
};

Square MakeSquare() {
  Square s;
  s.V.resize(4, 3);
  s.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  s.F.resize(2, 3);
  s.F << 0, 1, 2, 0, 2, 3;
  s.atlas.width = 64, s.atlas.height = 32;
  s.atlas.uv.resize(6, 2);
  s.atlas.uv << 4, 4, 26, 4, 26, 26, 36, 4, 58, 26, 36, 26;
  s.atlas.F_uv.resize(2, 3);
  s.atlas.F_uv << 0, 1, 2, 3, 4, 5;
  s.atlas.face_chart.resize(2);
  s.atlas.face_chart << 0, 1;
  s.atlas.num_charts = 2;
  return s;
}

TEST(VertexColoursFromAtlas, AveragesTheVertexsCornersOverItsCharts) {
  const Square s = MakeSquare();
  cv::Mat image(32, 64, CV_8UC3, cv::Scalar(0, 0, 0));
  image(cv::Rect(0, 0, 32, 32)).setTo(cv::Scalar(0, 0, 200));   // chart 0: red
  image(cv::Rect(32, 0, 32, 32)).setTo(cv::Scalar(100, 0, 0));  // chart 1: blue
  const std::vector<cv::Vec3b> c = VertexColoursFromAtlas(4, s.F, s.atlas, image);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[1], cv::Vec3b(0, 0, 200)) << "only in chart 0";
  EXPECT_EQ(c[3], cv::Vec3b(100, 0, 0)) << "only in chart 1";
  EXPECT_EQ(c[0], cv::Vec3b(50, 0, 100)) << "one corner in each chart";
  EXPECT_EQ(c[2], cv::Vec3b(50, 0, 100));
  EXPECT_THROW(VertexColoursFromAtlas(4, s.F, s.atlas, cv::Mat(8, 8, CV_8UC3)),
               std::invalid_argument);
}

TEST(WriteVertexColourPly, WritesPositionsAndRgbThatReadBack) {
  const Square s = MakeSquare();
  const std::vector<cv::Vec3b> bgr = {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}, {10, 11, 250}};
  const fs::path path = fs::temp_directory_path() / "mvcap_vertex_colours.ply";
  std::string error;
  ASSERT_TRUE(WriteVertexColourPly(path.string(), s.V, s.F, bgr, &error)) << error;
  TriMesh read;
  ASSERT_TRUE(ReadMesh(path.string(), &read, &error)) << error;
  EXPECT_EQ(read.F, s.F);
  EXPECT_LT((read.V - s.V).cwiseAbs().maxCoeff(), 1e-6);
  // The body after the header: per vertex 3 floats and R, G, B.
  std::ifstream in(path, std::ios::binary);
  std::stringstream all;
  all << in.rdbuf();
  const std::string bytes = all.str();
  const size_t body = bytes.find("end_header\n") + std::strlen("end_header\n");
  for (int v = 0; v < 4; ++v)
    for (int ch = 0; ch < 3; ++ch)
      EXPECT_EQ(static_cast<uint8_t>(bytes[body + v * 15 + 12 + ch]), bgr[v][2 - ch])
          << "vertex " << v;
  EXPECT_THROW(WriteVertexColourPly(path.string(), s.V, s.F, {bgr[0]}, &error),
               std::invalid_argument);
  fs::remove(path);
}

}  // namespace
}  // namespace mvcap
