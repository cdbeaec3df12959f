# Tests of studio/.
mvcap_add_test(NAME studio/body SRCS body_test.cc LINK mvcap::studio)
mvcap_add_test(NAME studio/motion SRCS motion_test.cc LINK mvcap::studio)
mvcap_add_test(NAME studio/bvh_retarget SRCS bvh_retarget_test.cc LINK mvcap::studio)
mvcap_add_test(NAME studio/makehuman_body SRCS makehuman_body_test.cc LINK mvcap::studio)
mvcap_add_test(NAME studio/board_path SRCS board_path_test.cc LINK mvcap::studio)
mvcap_add_test(NAME studio/take_writer SRCS take_writer_test.cc LINK mvcap::studio opencv_imgproc)
mvcap_add_test(NAME studio/fixture_poses SRCS fixture_poses_test.cc LINK mvcap::studio)
# The committed fixtures against their manifest (quick), and a full regeneration compared
# bit-for-bit (slow: it renders both takes).
mvcap_add_test(NAME studio/fixtures SRCS fixtures_test.cc)
if(MVCAP_BUILD_TESTS)
  target_compile_definitions(studio_fixtures PRIVATE MVCAP_BINARY="$<TARGET_FILE:mvcap>")
  add_dependencies(studio_fixtures mvcap)
  set_tests_properties(studio/fixtures PROPERTIES
    ENVIRONMENT "GTEST_FILTER=Fixtures.MatchTheirManifest")
  add_test(NAME studio/fixtures_regenerate
    COMMAND studio_fixtures --gtest_filter=Fixtures.RegenerateBitForBit)
  math(EXPR _timeout "1800 * ${MVCAP_TEST_TIMEOUT_SCALE}")
  set_tests_properties(studio/fixtures_regenerate PROPERTIES LABELS "slow" TIMEOUT ${_timeout})
endif()
