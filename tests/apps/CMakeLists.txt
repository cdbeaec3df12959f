# Tests of the mvcap command.
mvcap_add_test(NAME apps/mvcap SRCS mvcap_test.cc LINK nlohmann_json::nlohmann_json)
if(MVCAP_BUILD_TESTS)
  target_compile_definitions(apps_mvcap PRIVATE MVCAP_BINARY="$<TARGET_FILE:mvcap>")
  add_dependencies(apps_mvcap mvcap)
endif()
