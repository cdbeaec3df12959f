# Tests of tracking/.
mvcap_add_test(NAME tracking/silhouette SRCS silhouette_test.cc
  LINK mvcap::tracking opencv_imgproc)
mvcap_add_test(NAME tracking/pose_space SRCS pose_space_test.cc
  LINK mvcap::tracking mvcap::studio)
mvcap_add_test(NAME tracking/nearest_point_grid SRCS nearest_point_grid_test.cc
  LINK mvcap::tracking)
mvcap_add_test(NAME tracking/refreshed_least_squares SRCS refreshed_least_squares_test.cc
  LINK mvcap::tracking)
mvcap_add_test(NAME tracking/pose_tracker SRCS pose_tracker_test.cc
  LINK mvcap::tracking mvcap::studio mvcap::render opencv_imgproc)
mvcap_add_test(NAME tracking/tracker_state SRCS tracker_state_test.cc
  LINK mvcap::tracking mvcap::studio mvcap::render opencv_imgproc)
mvcap_add_test(NAME tracking/take_tracker SRCS take_tracker_test.cc
  LINK mvcap::tracking mvcap::studio mvcap::render opencv_imgproc nlohmann_json::nlohmann_json)
mvcap_add_test(NAME tracking/bvh_blender SRCS bvh_blender_test.cc
  LINK mvcap::tracking mvcap::studio nlohmann_json::nlohmann_json LABELS slow TIMEOUT 900)
mvcap_add_test(NAME tracking/fixture_track SRCS fixture_track_test.cc
  LINK mvcap::tracking opencv_imgcodecs LABELS slow TIMEOUT 900)
mvcap_add_test(NAME tracking/gltf_template SRCS gltf_template_test.cc
  LINK mvcap::tracking mvcap::studio TinyGLTF::TinyGLTF)
if(MVCAP_BUILD_TESTS)
  # The quick test leaves out the Blender re-export, which runs from the same binary as a slow test.
  set_property(TEST tracking/gltf_template PROPERTY ENVIRONMENT "GTEST_FILTER=-*Blender*")
  add_test(NAME tracking/gltf_blender
    COMMAND tracking_gltf_template --gtest_filter=GltfTemplate.BlenderReExportReadsBack)
  math(EXPR _timeout "900 * ${MVCAP_TEST_TIMEOUT_SCALE}")
  set_tests_properties(tracking/gltf_blender PROPERTIES LABELS slow TIMEOUT ${_timeout})
endif()
mvcap_add_test(NAME tracking/rig_video_fit SRCS rig_video_fit_test.cc LINK mvcap::tracking)
mvcap_add_test(NAME tracking/fixture_error_sources SRCS fixture_error_sources_test.cc
  LINK mvcap::tracking opencv_imgcodecs LABELS slow TIMEOUT 900)
mvcap_add_test(NAME tracking/stable_background SRCS stable_background_test.cc
  LINK mvcap::tracking opencv_videoio)
mvcap_add_test(NAME tracking/hull_consistency SRCS hull_consistency_test.cc
  LINK mvcap::tracking mvcap::studio mvcap::render opencv_imgproc)
mvcap_add_test(NAME tracking/shape_adaptation SRCS shape_adaptation_test.cc
  LINK mvcap::tracking mvcap::studio mvcap::render opencv_imgproc)
mvcap_add_test(NAME tracking/surface_refinement SRCS surface_refinement_test.cc
  LINK mvcap::tracking mvcap::studio mvcap::render opencv_imgproc)
mvcap_add_test(NAME tracking/interpenetration SRCS interpenetration_test.cc
  LINK mvcap::tracking mvcap::studio)
mvcap_add_test(NAME tracking/floor_shadow SRCS floor_shadow_test.cc
  LINK mvcap::tracking mvcap::studio opencv_imgproc)
