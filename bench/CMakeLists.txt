# Speed lives here (Google Benchmark), not in unit tests. Run: build/bench/bench_forward
add_executable(bench_forward bench_forward.cpp)
target_link_libraries(bench_forward PRIVATE contactrod_scenes benchmark::benchmark contactrod_warnings)
target_compile_definitions(bench_forward PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# One 1024x768 frame of the renderer (OSMesa llvmpipe, one thread): build/bench/bench_render
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE contactrod_render contactrod_scenes benchmark::benchmark contactrod_warnings)
target_compile_definitions(bench_render PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Deterministic driver for callgrind instruction counts and tip-position checks (see vsnc_driver.cpp).
add_executable(vsnc_driver vsnc_driver.cpp)
target_link_libraries(vsnc_driver PRIVATE contactrod_scenes contactrod_warnings)
target_compile_definitions(vsnc_driver PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Vessel meshes: extraction, mesh gap query, capsule-chain candidate regions (issue 5 targets).
add_executable(bench_meshes bench_meshes.cpp)
target_link_libraries(bench_meshes PRIVATE contactrod_meshes contactrod_scenes benchmark::benchmark contactrod_warnings)
target_compile_definitions(bench_meshes PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Accuracy of the estimate on synthetic truth (issue 4 item 5, docs/estimation.md):
#   build/bench/accuracy_benchmark [--seeds 20] [--sequential] [-o out/accuracy] [case1 case2 exp1]
add_executable(accuracy_benchmark accuracy_benchmark.cpp)
target_link_libraries(accuracy_benchmark PRIVATE contactrod_scenes nlohmann_json::nlohmann_json contactrod_warnings)
target_compile_definitions(accuracy_benchmark PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# One estimation step with two contacts, warm and cold (issue 4 item 6): build/bench/bench_estimate
add_executable(bench_estimate bench_estimate.cpp)
target_link_libraries(bench_estimate PRIVATE contactrod_scenes benchmark::benchmark contactrod_warnings)
target_compile_definitions(bench_estimate PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Deterministic driver for callgrind instruction counts of that step (see estimate_driver.cpp).
add_executable(estimate_driver estimate_driver.cpp)
target_link_libraries(estimate_driver PRIVATE contactrod_scenes contactrod_warnings)
target_compile_definitions(estimate_driver PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
