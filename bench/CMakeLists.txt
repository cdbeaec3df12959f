# Google Benchmark programs.

# render/ (issue 2): rasterizer and image formation.
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE mvcap::render benchmark::benchmark_main)
target_compile_options(render_bench PRIVATE ${MVCAP_WARNINGS})
