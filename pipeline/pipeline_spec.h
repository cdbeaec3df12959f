#pragma once
/// What `mvcap run` and `mvcap batch` process: one take's inputs, its output folder and the
/// options of each stage, read from a pipeline file (OpenCV FileStorage YAML, the format of
/// rig.yaml; the `%YAML:1.0` header may be left out). Layout:
///
///     out: runs                  # output root; take NAME goes to runs/NAME (relative paths are
///                                # relative to the pipeline file's folder)
///     take: ../testdata/performance
///     rig: ../testdata/rig.yaml
///     template: ../testdata/bodies/template.json   # optional (default: the studio template)
///     scan: ../testdata/bodies/scan.ply            # animate
///     markers: markers.json                        # optional (animate)
///     first_frame: 0
///     frames: 8                  # 0 or absent: the rest of the take
///     stages: [track, animate, texture]
///     track:   { chunk_frames: 0, overlap_frames: 4, options: { no-overlays: "", failure-iou: 0.5
///     } } animate: { chunk_frames: 4, options: { preserve-volume: "" } } texture: { options: {
///     atlas-size: 256, cameras: "cam00,cam01,cam02" } } takes:                     # optional: a
///     batch; each entry overrides the keys above
///       - { name: a }
///       - { name: b, track: { options: { no-backward-pass: "" } } }
///
/// `options` are the stage subcommand's own options without the dashes: `key: value` becomes
/// `--key value`, an empty string a bare flag `--key`, "false" leaves the option out. Without
/// `takes` the file is one take named `name` (default: the file's stem).

#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>
#include <vector>

namespace mvcap {

/// The stages a pipeline knows, in their order.
const std::vector<std::string>& PipelineStageNames();

/// One stage of a take: its subcommand options and how it is cut into chunks.
struct StageSpec {
  std::string name;  ///< "track", "animate" or "texture"
  /// Subcommand options in file order: ("failure-iou", "0.5") -> --failure-iou 0.5; an empty
  /// value is a bare flag.
  std::vector<std::pair<std::string, std::string>> options;
  /// Frames per chunk (track and animate); 0: the whole range in one task.
  int chunk_frames = 0;
  /// Track: frames each chunk runs past its end, blended with the next chunk's start.
  int overlap_frames = 4;

  /// True when `option` (without dashes) is given and not "false".
  bool Has(const std::string& option) const;
};

/// One take through the pipeline.
struct TakeSpec {
  std::string name;
  std::string out_dir;  ///< absolute
  /// Input files by role (take, rig, template, scan, markers), absolute paths.
  std::map<std::string, std::string> inputs;
  int first_frame = 0;
  int frames = 0;  ///< 0: to the end of the take
  std::vector<StageSpec> stages;

  /// The stage of that name, or nullptr when the take does not run it.
  const StageSpec* Stage(const std::string& name) const;
  /// The input of that role, or "" when not given.
  std::string Input(const std::string& role) const;
};

/// Reads a pipeline file into one TakeSpec per take (one when it has no `takes` list). False
/// with a one-line `error` naming the file and key on a missing file, bad YAML, an unknown stage,
/// a negative chunk size, a duplicate take name or a missing required input (take, rig; scan for
/// animate).
bool ReadPipelineFile(const std::string& path, std::vector<TakeSpec>* takes, std::string* error);

/// A TakeSpec as JSON and back (the batch plan that cluster tasks read). FromJson throws
/// nlohmann::json::exception on a malformed document.
nlohmann::json TakeSpecToJson(const TakeSpec& take);
TakeSpec TakeSpecFromJson(const nlohmann::json& j);

}  // namespace mvcap
