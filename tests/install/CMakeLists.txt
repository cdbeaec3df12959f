# The installed package: `cmake --install` of this build into a temporary prefix, then a small
# program (consumer/) configured with find_package(mvcap) and built against it. Installs what is
# built (it never rebuilds the project); about 20 s, mostly find_package of OpenCV and Ceres.
set(_sanitize_flags "")
if(MVCAP_SANITIZE)
  set(_sanitize_flags "-fsanitize=${MVCAP_SANITIZE}")
endif()
add_test(NAME install/find_package
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
    -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DCXX_FLAGS=${_sanitize_flags}
    -DLINKER_FLAGS=${_sanitize_flags}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_install_test.cmake)
math(EXPR _timeout "300 * ${MVCAP_TEST_TIMEOUT_SCALE}")
set_tests_properties(install/find_package PROPERTIES LABELS quick TIMEOUT ${_timeout})
