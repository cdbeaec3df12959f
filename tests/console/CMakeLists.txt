# The console: unit tests, the server's security rules (C++), and end-to-end tests in headless
# Chromium driven by playwright-core (label browser; skipped with a message when node or
# chromium is missing).
foreach(name served_folders request_guard)
  mvcap_add_test(NAME console/${name} SRCS ${name}_test.cc LINK mvcap::console)
endforeach()
mvcap_add_test(NAME console/console_server SRCS console_server_test.cc
  LINK mvcap::console PkgConfig::HTTPLIB)

find_program(MVCAP_NODE node)
find_program(MVCAP_CHROMIUM NAMES chromium chromium-browser)
function(mvcap_add_browser_test name script)
  cmake_parse_arguments(ARG "" "TIMEOUT" "LABELS" ${ARGN})
  if(NOT MVCAP_NODE OR NOT MVCAP_CHROMIUM)
    add_test(NAME console/${name} COMMAND sh -c "echo 'skipped: node or chromium not found'; exit 77")
  else()
    add_test(NAME console/${name} COMMAND ${MVCAP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/${script})
  endif()
  # RESOURCE_LOCK: one browser test at a time (ctest -j2 ran browser_live beside browser_load:
  # two 8-camera replays and two Chromiums on 2 cores, and the live test's replay fell to 21 fps).
  math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * ${MVCAP_TEST_TIMEOUT_SCALE}")
  set_tests_properties(console/${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT ${ARG_TIMEOUT}
    LABELS "browser;${ARG_LABELS}" RESOURCE_LOCK console_browser
    ENVIRONMENT "MVCAP_BIN=$<TARGET_FILE:mvcap>;MVCAP_NODE_MODULES=${MVCAP_CONSOLE_NODE_MODULES};MVCAP_CHROMIUM=${MVCAP_CHROMIUM};MVCAP_TESTDATA_DIR=${PROJECT_SOURCE_DIR}/testdata;MVCAP_TEST_OUT=${CMAKE_CURRENT_BINARY_DIR}/browser_out")
endfunction()
mvcap_add_browser_test(browser_live live.mjs TIMEOUT 600)
mvcap_add_test(NAME console/live_source SRCS live_source_test.cc LINK mvcap::console)
mvcap_add_test(NAME console/live_session SRCS live_session_test.cc LINK mvcap::console)
mvcap_add_browser_test(browser_review review.mjs TIMEOUT 600)
mvcap_add_browser_test(browser_calibration calibration.mjs TIMEOUT 600)
mvcap_add_browser_test(browser_markers markers.mjs TIMEOUT 600)
mvcap_add_browser_test(browser_faults faults.mjs TIMEOUT 600)
# About a minute on a quiet machine (two 15 s CPU windows and a 10 s take); judges drops only
# when the load average is below the core count (see load.mjs).
mvcap_add_browser_test(browser_load load.mjs TIMEOUT 900 LABELS slow)
