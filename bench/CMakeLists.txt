# Speed lives here (Google Benchmark), not in unit tests. Run: build/bench/bench_forward
add_executable(bench_forward bench_forward.cpp)
target_link_libraries(bench_forward PRIVATE contactrod_scenes benchmark::benchmark contactrod_warnings)
target_compile_definitions(bench_forward PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
