# Small helpers in the COLMAP style: one library per module folder, tests named
# <module>/<name> so `ctest -R deform/` runs one module.

# mvcap_add_library(NAME name SRCS a.cc b.cc PUBLIC_LINK ... PRIVATE_LINK ...)
# Creates mvcap_<name> with the alias mvcap::<name>; includes are written from
# the project root ("calibration/camera.h"). Installed (cmake --install) as
# lib/libmvcap_<name>.a with the module's headers in include/mvcap/<name>/, exported
# as mvcap::<name> in lib/cmake/mvcap (find_package(mvcap); cmake/mvcapConfig.cmake.in).
function(mvcap_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;PUBLIC_LINK;PRIVATE_LINK" ${ARGN})
  add_library(mvcap_${ARG_NAME} STATIC ${ARG_SRCS})
  add_library(mvcap::${ARG_NAME} ALIAS mvcap_${ARG_NAME})
  target_include_directories(mvcap_${ARG_NAME} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${MVCAP_INSTALL_INCLUDEDIR}>)
  target_link_libraries(mvcap_${ARG_NAME} PUBLIC ${ARG_PUBLIC_LINK} PRIVATE ${ARG_PRIVATE_LINK})
  target_compile_options(mvcap_${ARG_NAME} PRIVATE ${MVCAP_WARNINGS})
  mvcap_install_library(${ARG_NAME})
endfunction()

# mvcap_install_library(name): install rules of mvcap_<name> (see mvcap_add_library).
function(mvcap_install_library name)
  set_target_properties(mvcap_${name} PROPERTIES EXPORT_NAME ${name})
  install(TARGETS mvcap_${name} EXPORT mvcapTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    INCLUDES DESTINATION ${MVCAP_INSTALL_INCLUDEDIR})
  file(GLOB headers ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
  install(FILES ${headers} DESTINATION ${MVCAP_INSTALL_INCLUDEDIR}/${name})
endfunction()

# mvcap_add_test(NAME module/name SRCS x_test.cc LINK ... [LABELS slow hardware])
function(mvcap_add_test)
  if(NOT MVCAP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "SRCS;LINK;LABELS" ${ARGN})
  string(REPLACE "/" "_" target ${ARG_NAME})
  add_executable(${target} ${ARG_SRCS})
  target_link_libraries(${target} PRIVATE ${ARG_LINK} GTest::gtest GTest::gtest_main)
  target_compile_options(${target} PRIVATE ${MVCAP_WARNINGS})
  target_compile_definitions(${target} PRIVATE
    MVCAP_TESTDATA_DIR="${PROJECT_SOURCE_DIR}/testdata"
    MVCAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  add_test(NAME ${ARG_NAME} COMMAND ${target})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  # Sanitizer builds run 2-4x slower (.ci/run-sanitizers sets 4).
  math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * ${MVCAP_TEST_TIMEOUT_SCALE}")
  set_tests_properties(${ARG_NAME} PROPERTIES TIMEOUT ${ARG_TIMEOUT})
  if(ARG_LABELS)
    set_tests_properties(${ARG_NAME} PROPERTIES LABELS "${ARG_LABELS}")
  else()
    set_tests_properties(${ARG_NAME} PROPERTIES LABELS "quick")
  endif()
endfunction()
