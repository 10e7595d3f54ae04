find_package(GTest REQUIRED)
include(GoogleTest)
function(contactrod_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main contactrod_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()
contactrod_test(test_cross_section contactrod_model)
contactrod_test(test_material contactrod_model)
contactrod_test(test_free_space contactrod_solver)
contactrod_test(test_linear_complementarity contactrod_solver)
contactrod_test(test_scene contactrod_scenes)
# Tests read scene files from the source tree.
set(CONTACTROD_SOURCE_DIR ${PROJECT_SOURCE_DIR})
foreach(t test_scene test_free_space)
  target_compile_definitions(${t} PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# End-to-end tests of the command-line tool: they run the built binary.
contactrod_test(test_cli contactrod_scenes nlohmann_json::nlohmann_json)
add_dependencies(test_cli contactrod)
target_compile_definitions(test_cli PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CONTACTROD_CLI="$<TARGET_FILE:contactrod>")
# The installed CMake package works for an outside project (find_package(contactrod)).
add_test(NAME package_consumer
  COMMAND ${CMAKE_COMMAND} -DBIN=${PROJECT_BINARY_DIR} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/package
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package-test -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run.cmake)
set_tests_properties(package_consumer PROPERTIES TIMEOUT 300)
contactrod_test(test_geometry contactrod_geometry)
contactrod_test(test_contact contactrod_scenes)
target_compile_definitions(test_contact PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The accuracy metrics of `contactrod compare` (MODEL.md §8).
contactrod_test(test_compare contactrod_scenes nlohmann_json::nlohmann_json)
# robot.geometry and environment in result.json (what the renderer draws).
contactrod_test(test_render_result contactrod_scenes nlohmann_json::nlohmann_json)
target_compile_definitions(test_render_result PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The renderer (render/, OSMesa) and `contactrod render` end to end (docs/rendering.md).
find_package(assimp REQUIRED)
contactrod_test(test_render contactrod_render contactrod_scenes assimp::assimp nlohmann_json::nlohmann_json)
target_compile_definitions(test_render PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
contactrod_test(test_cli_render nlohmann_json::nlohmann_json)
add_dependencies(test_cli_render contactrod)
target_compile_definitions(test_cli_render PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CONTACTROD_CLI="$<TARGET_FILE:contactrod>")
# Contact at large deflection (elastica reference) and the paper's case scenes (docs/scenes.md).
contactrod_test(test_scenes_contact contactrod_scenes)
target_compile_definitions(test_scenes_contact PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Vessel meshes: library tests and end-to-end tests of `contactrod constraints`.
contactrod_test(test_meshes contactrod_meshes contactrod_scenes)
target_compile_definitions(test_meshes PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
contactrod_test(test_meshes_cli contactrod_meshes contactrod_scenes)
add_dependencies(test_meshes_cli contactrod)
target_compile_definitions(test_meshes_cli PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CONTACTROD_CLI="$<TARGET_FILE:contactrod>")
# Derivatives of the equilibrium with respect to uncertain quantities (estimation, MODEL.md §8).
contactrod_test(test_sensitivity contactrod_scenes)
target_compile_definitions(test_sensitivity PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Estimation from the tip position (MODEL.md §8).
contactrod_test(test_estimation contactrod_scenes)
target_compile_definitions(test_estimation PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
contactrod_test(test_cli_estimate nlohmann_json::nlohmann_json)
add_dependencies(test_cli_estimate contactrod)
target_compile_definitions(test_cli_estimate PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CONTACTROD_CLI="$<TARGET_FILE:contactrod>")
