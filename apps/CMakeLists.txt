add_executable(mvcap
  mvcap.cc log.cc library_chatter.cc outputs.cc cli_util.cc cmd_demo.cc cmd_fixtures.cc cmd_capture.cc cmd_cameras.cc
  cmd_board.cc cmd_calibrate.cc cmd_rig.cc cmd_animate.cc
  cmd_track.cc cmd_silhouettes.cc cmd_blender.cc cmd_texture.cc
  cmd_run.cc cmd_batch.cc)
target_link_libraries(mvcap PRIVATE mvcap::pipeline mvcap::export mvcap::texture mvcap::tracking mvcap::studio mvcap::calibration mvcap::capture mvcap::deform mvcap::core
  CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs opencv_imgproc opencv_videoio OpenMeshCore)
target_compile_options(mvcap PRIVATE ${MVCAP_WARNINGS})
target_compile_definitions(mvcap PRIVATE MVCAP_DEFAULT_TESTDATA_DIR="${PROJECT_SOURCE_DIR}/testdata")
install(TARGETS mvcap RUNTIME DESTINATION bin)
if(MVCAP_WITH_CONSOLE)
  target_sources(mvcap PRIVATE cmd_console.cc)
  target_link_libraries(mvcap PRIVATE mvcap::console)
  set_source_files_properties(mvcap.cc PROPERTIES COMPILE_DEFINITIONS MVCAP_WITH_CONSOLE=1)
endif()
