# The source tree's C++ files are as clang-format 14 formats them (.clang-format at the top).
add_test(NAME style/clang_format
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_format.sh ${PROJECT_SOURCE_DIR})
math(EXPR _timeout "120 * ${MVCAP_TEST_TIMEOUT_SCALE}")
set_tests_properties(style/clang_format PROPERTIES LABELS quick SKIP_RETURN_CODE 77
                     TIMEOUT ${_timeout})
