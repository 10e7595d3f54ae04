# The command-line tool: wires scenes, model and solver together; no physics here.
add_executable(contactrod contactrod.cpp scene_setup.cpp simulate_command.cpp constraints_command.cpp)
# `contactrod estimate` (MODEL.md §8).
target_sources(contactrod PRIVATE estimate_command.cpp synth_command.cpp)
# glog::glog (from find_package(Ceres)): the CLI silences Ceres' log lines (contactrod.cpp).
target_link_libraries(contactrod PRIVATE contactrod_scenes contactrod_meshes CLI11::CLI11 glog::glog contactrod_warnings)
# `contactrod compare` (accuracy metrics between two result files).
target_sources(contactrod PRIVATE compare_command.cpp)
# `contactrod render` and simulate --render (render/, OSMesa).
target_sources(contactrod PRIVATE render_command.cpp)
target_link_libraries(contactrod PRIVATE contactrod_render)
install(TARGETS contactrod EXPORT contactrodTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
