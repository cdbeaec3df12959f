# Tests of the mvcap command.
mvcap_add_test(NAME apps/mvcap SRCS mvcap_test.cc LINK nlohmann_json::nlohmann_json)
# Reliability (all-or-nothing outputs, dangerous paths, usage errors, one stderr line): quick
# cases, and the slow ones that track, texture, calibrate and capture over good outputs.
mvcap_add_test(NAME apps/reliability SRCS reliability_test.cc LINK nlohmann_json::nlohmann_json)
# TIMEOUT: over ctest's 600 s at a load average of 18 (Kill.TrackOutputIsAlwaysWhole alone 226 s).
mvcap_add_test(NAME apps/reliability_slow SRCS reliability_slow_test.cc
  LINK nlohmann_json::nlohmann_json opencv_core opencv_videoio LABELS slow TIMEOUT 1800)
if(MVCAP_BUILD_TESTS)
  foreach(t apps_mvcap apps_reliability apps_reliability_slow)
    target_compile_definitions(${t} PRIVATE MVCAP_BINARY="$<TARGET_FILE:mvcap>")
    target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR})  # tests/support/
    add_dependencies(${t} mvcap)
  endforeach()
endif()
mvcap_add_test(NAME apps/reader_errors SRCS reader_errors_test.cc)
if(MVCAP_BUILD_TESTS)
  target_compile_definitions(apps_reader_errors PRIVATE MVCAP_BINARY="$<TARGET_FILE:mvcap>")
  target_include_directories(apps_reader_errors PRIVATE ${PROJECT_SOURCE_DIR})  # tests/support/
  add_dependencies(apps_reader_errors mvcap)
endif()
# Each writer keeps its own error when its temporary name is taken (library level, no mvcap run).
mvcap_add_test(NAME apps/writer_errors SRCS writer_errors_test.cc
  LINK mvcap::calibration mvcap::deform mvcap::tracking mvcap::pipeline opencv_core)
# The chatter capture of the mvcap command, compiled in: crashes still show their cause.
mvcap_add_test(NAME apps/library_chatter
  SRCS library_chatter_test.cc ${PROJECT_SOURCE_DIR}/apps/library_chatter.cc
  LINK opencv_core OpenMeshCore Threads::Threads)
if(MVCAP_BUILD_TESTS)
  target_include_directories(apps_library_chatter PRIVATE ${PROJECT_SOURCE_DIR})
endif()
