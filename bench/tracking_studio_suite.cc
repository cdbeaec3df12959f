// The synthetic half of the tracking development suite (not run by CI): renders takes of the
// studio's generated bodies, in several proportions, driven by the CMU motions in
// ../shared/data/mocap (the fast dance 94_01, the forward hops 01_01, the jumps of 14_19 with
// its Daz-style skeleton), with a long cast shadow on a textured floor, 8 cameras 640x480 at
// 30 fps, in the layout bench/tracking_suite scores (studio/suite_take.h). Takes already in
// --out are skipped; --score then runs tracking_suite on each.
//
// Usage: tracking_studio_suite [--out DIR] [--take NAME]... [--frames N] [--threads N] [--list]
//                              [--score] [--no-held-out]
// --out defaults to $XDG_CACHE_HOME/mvcap_suite_takes, else /tmp/mvcap_suite_takes; a folder
// inside the repository is refused. Writes DIR/STATUS.md (the takes present). Prints
// "skipped: ..." and exits 0 when ../shared/data/mocap is absent.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "studio/suite_take.h"

namespace fs = std::filesystem;
using namespace mvcap;

namespace {

struct Shape {
  const char* name;
  double height_m, girth_scale, shoulder_width_scale, leg_length_scale;
};

// Proportions around the template (1.75 m, 1, 1, 1), each far enough from it that a tracker
// using the template must adapt its shape.
constexpr Shape kTallThin{"tall_thin", 1.92, 0.82, 0.95, 1.05};
constexpr Shape kShortHeavy{"short_heavy", 1.58, 1.30, 1.10, 0.90};
constexpr Shape kLongLegs{"long_legs", 1.78, 0.95, 1.00, 1.12};
constexpr Shape kBroad{"broad", 1.72, 1.12, 1.20, 0.95};
// The MakeHuman base body (../shared/data/body/makehuman): its own proportions and skinning.
constexpr Shape kMakeHuman{"makehuman", 0, 0, 0, 0};

struct TakeDef {
  std::string name;
  const char* bvh;
  Shape shape;
  uint64_t floor_seed;
  /// A lighter, softer shadow (55% in the core, 3 cm penumbra) than ShadowedScene's (72%, 2 cm):
  /// the tracker's silhouettes held at 55% (under 1.2% false positives on dance94_short_heavy)
  /// and broke at 72% (27-91%), so the suite has takes of both.
  bool soft_shadow = false;
};

const std::vector<TakeDef>& Takes() {
  static const std::vector<TakeDef> takes = {
      {"dance94_short_heavy", "cmu_94_01_indian_dance.bvh", kShortHeavy, 21},
      {"hop01_tall_thin", "cmu_01_01_hop_fairmotion.bvh", kTallThin, 22},
      {"jump14_long_legs", "cmu_14_19.bvh", kLongLegs, 23},
      {"dance94_makehuman", "cmu_94_01_indian_dance.bvh", kMakeHuman, 27},
      {"jump14_makehuman", "cmu_14_19.bvh", kMakeHuman, 28},
      {"dance94_tall_thin_soft", "cmu_94_01_indian_dance.bvh", kTallThin, 24, true},
      {"hop01_broad_soft", "cmu_01_01_hop_fairmotion.bvh", kBroad, 25, true},
      {"jump14_short_heavy_soft", "cmu_14_19.bvh", kShortHeavy, 26, true},
  };
  return takes;
}

SuiteTakeSpec Spec(const TakeDef& t, int frames, int threads) {
  SuiteTakeSpec s;
  s.bvh_path = (fs::path(MVCAP_SHARED_DATA_DIR) / "mocap" / t.bvh).string();
  s.frames = frames;
  s.body.height_m = t.shape.height_m;
  s.body.girth_scale = t.shape.girth_scale;
  s.body.shoulder_width_scale = t.shape.shoulder_width_scale;
  s.body.leg_length_scale = t.shape.leg_length_scale;
  s.body.target_triangles = 8000;
  if (std::string(t.shape.name) == kMakeHuman.name)
    s.makehuman_dir = (fs::path(MVCAP_SHARED_DATA_DIR) / "body" / "makehuman").string();
  s.scene = SuiteTakeSpec::ShadowedScene(t.floor_seed);
  if (t.soft_shadow) {
    s.scene.lighting.shadow_strength = 0.55;
    s.scene.lighting.shadow_blur_m = 0.03;
  }
  s.rig.radius_m = 3.6;  // as the Blender takes (about 3.5 m): the performer about 280 px tall
  s.threads = threads;
  return s;
}

fs::path DefaultOut() {
  const char* cache = std::getenv("XDG_CACHE_HOME");
  return fs::path(cache && *cache ? cache : "/tmp") / "mvcap_suite_takes";
}

bool InsideRepository(const fs::path& out) {
  const fs::path repo = fs::weakly_canonical(MVCAP_SOURCE_DIR);
  const fs::path o = fs::weakly_canonical(fs::absolute(out));
  const auto [end, _] = std::mismatch(repo.begin(), repo.end(), o.begin(), o.end());
  return end == repo.end();
}

/// STATUS.md: one table row per take present in `out` (from its gt/setup.json).
void WriteStatus(const fs::path& out) {
  std::string text =
      "# Synthetic tracking-suite takes (bench/tracking_studio_suite)\n\n"
      "Score one with `build/bench/tracking_suite --data " +
      out.string() +
      " --take NAME`.\n\n"
      "| take | motion | BVH frames | frames | fps | body: height m / girth / shoulders / legs | "
      "leg scale | root path extent m | shadow: core / penumbra m "
      "|\n|---|---|---|---|---|---|---|---|---|\n";
  for (const TakeDef& t : Takes()) {
    std::ifstream in(out / t.name / "gt" / "setup.json");
    if (!in) continue;
    const nlohmann::json j = nlohmann::json::parse(in);
    const int first = j["first_bvh_frame"], step = j["bvh_step"], frames = j["frames"];
    const bool makehuman = j["body"].value("makehuman", false);
    char shape[128];
    std::snprintf(shape, sizeof(shape), "%s: %.2f / %.2f / %.2f / %.2f", t.shape.name,
                  j["body"]["height_m"].get<double>(), j["body"]["girth_scale"].get<double>(),
                  j["body"]["shoulder_width_scale"].get<double>(),
                  j["body"]["leg_length_scale"].get<double>());
    char row[512];
    std::snprintf(row, sizeof(row),
                  "| %s | %s | %d-%d every %d | %d | %.0f | %s | %.3f | %.2f | %.2f / %.2f |\n",
                  t.name.c_str(), t.bvh, first, first + (frames - 1) * step, step, frames,
                  j["fps"].get<double>(),
                  makehuman ? "MakeHuman base body (A-pose, its own skinning)" : shape,
                  j["leg_scale"].get<double>(), j["root_path_extent_m"].get<double>(),
                  j["shadow_strength"].get<double>(), j["shadow_blur_m"].get<double>());
    text += row;
  }
  const fs::path tmp = out / ".STATUS.md.tmp";
  std::ofstream(tmp) << text;
  fs::rename(tmp, out / "STATUS.md");
}

[[noreturn]] void Usage() {
  std::fprintf(stderr,
               "usage: tracking_studio_suite [--out DIR] [--take NAME]... [--frames N] "
               "[--threads N] [--list] [--score] [--no-held-out]\n");
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  fs::path out = DefaultOut();
  std::vector<std::string> names;
  int frames = 50, threads = 2;
  bool list = false, score = false, held_out = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> std::string {
      if (i + 1 >= argc) Usage();
      return argv[++i];
    };
    if (a == "--out")
      out = next();
    else if (a == "--take")
      names.push_back(next());
    else if (a == "--frames")
      frames = std::atoi(next().c_str());
    else if (a == "--threads")
      threads = std::atoi(next().c_str());
    else if (a == "--list")
      list = true;
    else if (a == "--score")
      score = true;
    else if (a == "--no-held-out")
      held_out = false;
    else
      Usage();
  }
  if (frames < 2 || threads < 1) Usage();
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  if (list) {
    for (const TakeDef& t : Takes()) std::printf("%s %s %s\n", t.name.c_str(), t.bvh, t.shape.name);
    return 0;
  }
  if (!fs::is_directory(fs::path(MVCAP_SHARED_DATA_DIR) / "mocap")) {
    std::printf("skipped: %s/mocap is absent\n", MVCAP_SHARED_DATA_DIR);
    return 0;
  }
  if (InsideRepository(out)) {
    std::fprintf(stderr, "mvcap: error: --out %s lies inside the repository\n",
                 out.string().c_str());
    return 2;
  }
  for (const std::string& n : names) {
    bool known = false;
    for (const TakeDef& t : Takes()) known |= t.name == n;
    if (!known) {
      std::fprintf(stderr, "mvcap: error: unknown take %s (see --list)\n", n.c_str());
      return 2;
    }
  }
  fs::create_directories(out);
  int status = 0;
  for (const TakeDef& t : Takes()) {
    if (!names.empty() && std::find(names.begin(), names.end(), t.name) == names.end()) continue;
    const fs::path dir = out / t.name;
    if (fs::exists(dir)) {
      std::printf("%s: present, skipped\n", t.name.c_str());
    } else {
      SuiteTakeReport report;
      std::string error;
      if (!WriteSuiteTake(Spec(t, frames, threads), dir.string(), &report, &error)) {
        std::fprintf(stderr, "mvcap: error: %s: %s\n", t.name.c_str(), error.c_str());
        status = 1;
        continue;
      }
      std::printf("%s: %s\n", t.name.c_str(), report.BriefReport().c_str());
      WriteStatus(out);
    }
    if (score) {
      const std::string cmd = std::string("'") + MVCAP_TRACKING_SUITE + "' --data '" +
                              out.string() + "' --out '" + (out / ".scores").string() +
                              "' --take " + t.name + (held_out ? "" : " --no-held-out");
      status |= std::system(cmd.c_str()) != 0;
    }
  }
  WriteStatus(out);
  return status;
}
