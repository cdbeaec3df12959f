# Google Benchmark programs.

add_executable(deform_bench deform_bench.cc)
target_link_libraries(deform_bench PRIVATE mvcap::studio mvcap::deform benchmark::benchmark)
target_compile_options(deform_bench PRIVATE ${MVCAP_WARNINGS})

# render/: rasterizer and image formation.
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE mvcap::render benchmark::benchmark_main)
target_compile_options(render_bench PRIVATE ${MVCAP_WARNINGS})

# capture/: eight fake GigE Vision cameras recorded together (root, aravis-tools).
if(MVCAP_WITH_ARAVIS)
  add_executable(capture_bench capture_bench.cc)
  target_link_libraries(capture_bench PRIVATE mvcap::capture mvcap::test_support benchmark::benchmark
    spdlog::spdlog)
  target_compile_options(capture_bench PRIVATE ${MVCAP_WARNINGS})
endif()

# calibration/: board detection frames/s, 8-camera ring calibration.
add_executable(calibration_bench calibration_bench.cc)
target_link_libraries(calibration_bench PRIVATE mvcap::calibration mvcap::test_support opencv_imgproc
  benchmark::benchmark_main)
target_compile_options(calibration_bench PRIVATE ${MVCAP_WARNINGS})
# calibration/: reported standard deviations against actual errors over fixture noise seeds
# (regenerates the fixtures per seed; one long run, prints figures).
add_executable(calibration_uncertainty_seeds calibration_uncertainty_seeds.cc)
target_link_libraries(calibration_uncertainty_seeds PRIVATE mvcap::studio mvcap::calibration)
target_compile_options(calibration_uncertainty_seeds PRIVATE ${MVCAP_WARNINGS})
# calibration/: the caliscope session against caliscope's rig, whole and split in halves
# (measures whether the reported uncertainty covers the differences between runs).
add_executable(calibration_caliscope_sessions calibration_caliscope_sessions.cc)
target_link_libraries(calibration_caliscope_sessions PRIVATE mvcap::calibration mvcap::capture)
target_compile_options(calibration_caliscope_sessions PRIVATE ${MVCAP_WARNINGS})

# tracking/: silhouettes + pose fitting, 8 cameras at 640x480.
add_executable(tracking_bench tracking_bench.cc)
target_link_libraries(tracking_bench PRIVATE mvcap::tracking mvcap::studio mvcap::render benchmark::benchmark)
target_compile_options(tracking_bench PRIVATE ${MVCAP_WARNINGS})

# tracking/: the real-video measurement on ../shared/data/video/pose2sim_single (prints
# figures; skips when the data are absent). Not a Google Benchmark: one long run.
add_executable(pose2sim_real pose2sim_real.cc)
target_link_libraries(pose2sim_real PRIVATE mvcap::tracking mvcap::studio opencv_imgproc opencv_imgcodecs opencv_videoio)
target_compile_options(pose2sim_real PRIVATE ${MVCAP_WARNINGS})
target_compile_definitions(pose2sim_real PRIVATE
  MVCAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")

# tracking/: the development suite (Blender-rendered takes in ../shared/data/video/blender_dev):
# limb-joint error, IoU per camera and held out, silhouette IoU against the exact masks. Prints
# figures; skips when the data are absent.
add_executable(tracking_suite tracking_suite.cc)
target_link_libraries(tracking_suite PRIVATE mvcap::tracking mvcap::studio opencv_imgproc opencv_imgcodecs opencv_videoio)
target_compile_options(tracking_suite PRIVATE ${MVCAP_WARNINGS})
target_compile_definitions(tracking_suite PRIVATE
  MVCAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  MVCAP_TESTDATA_DIR="${PROJECT_SOURCE_DIR}/testdata")

# tracking/: the synthetic half of the development suite: renders studio takes (generated bodies
# driven by the CMU BVHs in ../shared/data/mocap, cast shadows on textured floors) into a cache
# folder in tracking_suite's layout, and optionally scores them with it.
add_executable(tracking_studio_suite tracking_studio_suite.cc)
target_link_libraries(tracking_studio_suite PRIVATE mvcap::studio nlohmann_json::nlohmann_json)
target_compile_options(tracking_studio_suite PRIVATE ${MVCAP_WARNINGS})
target_compile_definitions(tracking_studio_suite PRIVATE
  MVCAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  MVCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MVCAP_TRACKING_SUITE="$<TARGET_FILE:tracking_suite>")
add_dependencies(tracking_studio_suite tracking_suite)

# texture/: static texture of the 60-frame fixture from 8 cameras, dynamic atlases.
add_executable(texture_bench texture_bench.cc)
target_link_libraries(texture_bench PRIVATE mvcap::texture mvcap::deform mvcap::studio benchmark::benchmark)
target_compile_options(texture_bench PRIVATE ${MVCAP_WARNINGS})
target_compile_definitions(texture_bench PRIVATE MVCAP_TESTDATA_DIR="${PROJECT_SOURCE_DIR}/testdata")

# console/: the marker placement view's cost per edit on the fixture's 15k-vertex scan.
if(MVCAP_WITH_CONSOLE)
  add_executable(console_bench console_bench.cc)
  target_link_libraries(console_bench PRIVATE mvcap::console mvcap::deform benchmark::benchmark)
  target_compile_options(console_bench PRIVATE ${MVCAP_WARNINGS})
  target_compile_definitions(console_bench PRIVATE MVCAP_TESTDATA_DIR="${PROJECT_SOURCE_DIR}/testdata")
  # The live rig's cost per frame: replay, encode per codec, the 8-camera recorder.
  add_executable(console_bench_recording console_bench_recording.cc)
  target_link_libraries(console_bench_recording PRIVATE mvcap::capture benchmark::benchmark)
  target_compile_options(console_bench_recording PRIVATE ${MVCAP_WARNINGS})
  target_compile_definitions(console_bench_recording PRIVATE MVCAP_TESTDATA_DIR="${PROJECT_SOURCE_DIR}/testdata")
endif()
