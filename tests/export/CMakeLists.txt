# Tests of export/: `mvcap blender` end to end (starts Blender: slow).
mvcap_add_test(NAME export/blender_scene SRCS blender_scene_test.cc
  LINK mvcap::export mvcap::tracking mvcap::studio nlohmann_json::nlohmann_json opencv_calib3d
  LABELS slow TIMEOUT 900)
if(MVCAP_BUILD_TESTS)
  target_compile_definitions(export_blender_scene PRIVATE MVCAP_BINARY="$<TARGET_FILE:mvcap>"
                             MVCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(export_blender_scene mvcap)
endif()
