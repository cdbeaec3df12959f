// Atlas construction on the fixture's template body: charts do not overlap, keep their padding,
// stay inside the atlas, and have bounded stretch and density spread; OBJ texture coordinates.

#include "texture/atlas.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "deform/skinned_mesh.h"
#include "texture/texel_map.h"

namespace mvcap {
namespace {

const std::filesystem::path kFixtures = MVCAP_TESTDATA_DIR;

TriMesh TemplateBody() {
  SkinnedMesh body;
  std::string error;
  EXPECT_TRUE(ReadSkinnedMesh((kFixtures / "bodies" / "template.ply").string(),
                              (kFixtures / "bodies" / "template.json").string(), &body, &error))
      << error;
  return body.mesh;
}

/// Chart id of every texel whose centre lies inside a face's UV triangle (-1 = none), counting
/// texels claimed by two faces of different charts.
cv::Mat ChartImage(const Atlas& atlas, int num_faces, int* overlaps) {
  cv::Mat chart(atlas.height, atlas.width, CV_32S, cv::Scalar(-1));
  *overlaps = 0;
  const TexelMap map = BuildTexelMap(atlas, num_faces, 0.0);
  for (int i = 0; i < map.size(); ++i)
    chart.at<int>(map.texel[i] / map.width, map.texel[i] % map.width) =
        atlas.face_chart[map.face[i]];
  // A second pass per face finds texels another chart already owns.
  for (int f = 0; f < num_faces; ++f) {
    const Eigen::Vector2d a = atlas.uv.row(atlas.F_uv(f, 0)), b = atlas.uv.row(atlas.F_uv(f, 1)),
                          c = atlas.uv.row(atlas.F_uv(f, 2));
    const Eigen::Vector2d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    for (int y = std::max(0, int(std::floor(lo.y())));
         y <= std::min(atlas.height - 1, int(std::ceil(hi.y()))); ++y)
      for (int x = std::max(0, int(std::floor(lo.x())));
           x <= std::min(atlas.width - 1, int(std::ceil(hi.x()))); ++x) {
        const Eigen::Vector2d p(x, y);
        auto side = [&](const Eigen::Vector2d& s, const Eigen::Vector2d& e) {
          return (e - s).x() * (p - s).y() - (e - s).y() * (p - s).x();
        };
        const double s0 = side(a, b), s1 = side(b, c), s2 = side(c, a);
        const bool inside =
            (s0 > 1e-9 && s1 > 1e-9 && s2 > 1e-9) || (s0 < -1e-9 && s1 < -1e-9 && s2 < -1e-9);
        if (inside && chart.at<int>(y, x) != atlas.face_chart[f]) ++*overlaps;
      }
  }
  return chart;
}

TEST(BuildAtlas, ChartsDoNotOverlapAndKeepTheirPadding) {
  const TriMesh body = TemplateBody();
  AtlasOptions options;
  options.size_texels = 512;
  const Atlas atlas = BuildAtlas(body, {}, options);
  ASSERT_NO_THROW(atlas.Check(body.F.rows()));
  EXPECT_GT(atlas.num_charts, 1);
  // Every UV inside the atlas.
  EXPECT_GE(atlas.uv.minCoeff(), -0.5);
  EXPECT_LE(atlas.uv.col(0).maxCoeff(), atlas.width - 0.5);
  EXPECT_LE(atlas.uv.col(1).maxCoeff(), atlas.height - 0.5);
  int overlaps = 0;
  const cv::Mat chart = ChartImage(atlas, body.F.rows(), &overlaps);
  EXPECT_EQ(overlaps, 0);
  // No texel of another chart within the padding (Chebyshev distance) of a chart's texel.
  int violations = 0;
  const int pad = options.padding_texels;
  for (int y = 0; y < chart.rows; ++y)
    for (int x = 0; x < chart.cols; ++x) {
      const int c = chart.at<int>(y, x);
      if (c < 0) continue;
      for (int dy = -pad; dy <= pad; ++dy)
        for (int dx = -pad; dx <= pad; ++dx) {
          const int yy = y + dy, xx = x + dx;
          if (yy < 0 || xx < 0 || yy >= chart.rows || xx >= chart.cols) continue;
          const int d = chart.at<int>(yy, xx);
          violations += d >= 0 && d != c;
        }
    }
  EXPECT_EQ(violations, 0);
}

TEST(BuildAtlas, StretchAndDensityStayWithinTheProjectionBound) {
  const TriMesh body = TemplateBody();
  AtlasOptions options;
  options.size_texels = 1024;
  const Atlas atlas = BuildAtlas(body, {}, options);
  const AtlasSummary s = SummarizeAtlas(body, atlas);
  // Orthographic projection along the chart's direction: stretch = 1 / cos(angle), and a face is
  // at most max_merge_angle_deg from its chart's direction.
  const double bound = 1.0 / std::cos(options.max_merge_angle_deg * M_PI / 180.0);
  EXPECT_GE(s.worst_stretch, 1.0);
  EXPECT_LE(s.worst_stretch, bound + 1e-6);
  // With 14 directions most faces are within 35 degrees: mean stretch below 1 / cos(35 deg).
  EXPECT_LT(s.mean_stretch, 1.0 / std::cos(35.0 * M_PI / 180.0));
  // One scale for every chart: densities differ only by the projection's area factor (<= bound).
  EXPECT_GE(s.density_spread, 1.0);
  EXPECT_LE(s.density_spread, std::sqrt(bound));
  EXPECT_EQ(s.degenerate_faces, 0);
  EXPECT_GT(s.fill, 0.0);
}

TEST(ReadObjWithUvs, KeepsTheFilesTextureCoordinatesAndIslands) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "mvcap_atlas_test.obj";
  {
    std::ofstream o(path);
    o << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n"
      << "vt 0 0\nvt 0.5 0\nvt 0.5 0.5\nvt 0 0.5\nvt 0.75 0.75\nvt 1 0.75\nvt 1 1\n"
      << "f 1/1 2/2 3/3 4/4\nf 2/5 5/6 3/7\n";
  }
  TriMesh mesh;
  Atlas atlas;
  std::string error;
  ASSERT_TRUE(ReadObjWithUvs(path.string(), 256, 128, &mesh, &atlas, &error)) << error;
  EXPECT_EQ(mesh.F.rows(), 3);  // the quad is fan-triangulated
  EXPECT_EQ(atlas.num_charts, 2);
  // vt (0.5, 0.5) -> texel (0.5 * 256 - 0.5, (1 - 0.5) * 128 - 0.5).
  EXPECT_DOUBLE_EQ(atlas.uv(2, 0), 127.5);
  EXPECT_DOUBLE_EQ(atlas.uv(2, 1), 63.5);
  EXPECT_EQ(atlas.face_chart[0], atlas.face_chart[1]);
  EXPECT_NE(atlas.face_chart[0], atlas.face_chart[2]);
  std::filesystem::remove(path);
}

TEST(ReadObjWithUvs, FailsOnAFaceWithoutTextureCoordinates) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "mvcap_atlas_test_novt.obj";
  {
    std::ofstream o(path);
    o << "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";
  }
  TriMesh mesh;
  Atlas atlas;
  std::string error;
  EXPECT_FALSE(ReadObjWithUvs(path.string(), 64, 64, &mesh, &atlas, &error));
  EXPECT_NE(error.find("mvcap_atlas_test_novt.obj"), std::string::npos);
  std::filesystem::remove(path);
}

TEST(ReadObjWithUvs, BadIndicesAndCoordinatesNameTheLine) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  struct Case {
    const char* name;
    const char* text;
    const char* message;
  };
  for (const Case& c :
       {Case{"mvcap_atlas_index.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 9/1\n",
             ":5: face 0 refers to vertex 9 but the file has 3 vertices"},
        Case{"mvcap_atlas_vt.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/x\n",
             ":5: bad texture coordinate index in '3/x'"},
        Case{"mvcap_atlas_vtnan.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt nan 0\nf 1/1 2/1 3/1\n",
             ":4: texture coordinate 0 needs 2 finite numbers"},
        Case{"mvcap_atlas_far.obj", "v 0 0 0\nv 1e30 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",
             ":2: vertex 1: coordinate x = 1e+30 is beyond"},
        Case{"mvcap_atlas_big.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/99999999999\n",
             ":5: bad texture coordinate index"}}) {
    const std::filesystem::path path = dir / c.name;
    std::ofstream(path) << c.text;
    TriMesh mesh;
    Atlas atlas;
    std::string error;
    EXPECT_FALSE(ReadObjWithUvs(path.string(), 64, 64, &mesh, &atlas, &error)) << c.name;
    EXPECT_NE(error.find(path.string() + c.message), std::string::npos) << error;
    std::filesystem::remove(path);
  }
}

}  // namespace
}  // namespace mvcap
