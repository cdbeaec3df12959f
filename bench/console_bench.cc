// The marker placement view's edit cost (the target: the current frame's deformed scan within
// 1 s of an edit for a 15k-vertex scan): MarkerEditor on the fixture's 15k-vertex scan and the
// studio template. BM_MarkerEdit: one add per iteration (a low-rank edit of the deformation
// against the last full precompute, then a solve of the current frame), undone by a delete
// outside the timing; BM_MarkerEditPrecompute: the same add when every edit precomputes in full
// (the cost before low-rank edits); BM_MarkerFrameChange: a frame change (a solve only).

#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>

#include "console/marker_editor.h"
#include "deform/mesh_io.h"

namespace {
namespace fs = std::filesystem;

const std::string kTestdata = MVCAP_TESTDATA_DIR;

std::unique_ptr<mvcap::MarkerEditor> OpenEditor() {
  // A one-frame template sequence: the template at rest.
  const fs::path seq = fs::temp_directory_path() / "mvcap_console_bench" / "template_mesh";
  fs::create_directories(seq);
  mvcap::TriMesh mesh;
  std::string error;
  if (!mvcap::ReadMesh(kTestdata + "/bodies/template.ply", &mesh, &error) ||
      !mvcap::WriteMesh((seq / "000000.ply").string(), mesh, &error) ||
      !mvcap::WriteMesh((seq / "000001.ply").string(), mesh, &error))
    return nullptr;
  mvcap::MarkerEditorInputs inputs;
  inputs.scan = kTestdata + "/bodies/scan.ply";
  inputs.template_skin = kTestdata + "/bodies/template.json";
  inputs.template_seq = seq.string();
  inputs.save_path = (seq.parent_path() / "markers.json").string();
  return mvcap::MarkerEditor::Open(inputs, &error);
}

void BM_MarkerEdit(benchmark::State& state) {
  auto editor = OpenEditor();
  if (!editor) return state.SkipWithError("cannot open the fixture");
  editor->set_low_rank_edits(state.range(0) != 0);
  const int marker_count = static_cast<int>(editor->State()["markers"].size());
  std::string error;
  for (auto _ : state) {
    if (!editor->Add(1, -1, &error)) return state.SkipWithError(error.c_str());
    state.PauseTiming();
    const nlohmann::json edit = editor->State()["last_edit"];
    state.counters["low_rank"] = edit["mode"].get<std::string>() == "low-rank";
    state.counters["edit_s"] = edit["edit_s"].get<double>();
    state.counters["changed_vertices"] = edit["changed_vertices"].get<double>();
    state.counters["harmonic_s"] = edit["harmonic_s"].get<double>();
    state.counters["solve_ms"] = edit["solve_ms"].get<double>();
    state.counters["total_ms"] = edit["total_ms"].get<double>();
    editor->Delete(marker_count, &error);
    state.ResumeTiming();
  }
  state.counters["vertices"] = editor->State()["last_edit"]["vertices"].get<double>();
}
// Arg 1: low-rank edits (the console's default); arg 0: a full precompute per edit.
BENCHMARK(BM_MarkerEdit)
    ->Arg(1)
    ->Arg(0)
    ->ArgName("low_rank")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5)
    ->UseRealTime();

void BM_MarkerFrameChange(benchmark::State& state) {
  auto editor = OpenEditor();
  if (!editor) return state.SkipWithError("cannot open the fixture");
  std::string error;
  int frame = 0;
  for (auto _ : state) {
    frame = 1 - frame;
    if (!editor->SetFrame(frame, &error)) return state.SkipWithError(error.c_str());
  }
}
BENCHMARK(BM_MarkerFrameChange)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
