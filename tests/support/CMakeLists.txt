# Test support: code that tests and benchmarks share and no product library or the mvcap binary
# may link: the fake GigE Vision camera (runs `ip addr add` and a child process), the synthetic
# calibration ring, and the mvcap runner (run_mvcap.h, header-only). Not installed.
add_library(mvcap_test_support STATIC fake_gv_camera.cc calibration_ring.cc)
add_library(mvcap::test_support ALIAS mvcap_test_support)
target_include_directories(mvcap_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mvcap_test_support PUBLIC mvcap::calibration Eigen3::Eigen)
target_compile_options(mvcap_test_support PRIVATE ${MVCAP_WARNINGS})
