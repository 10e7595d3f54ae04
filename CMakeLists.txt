cmake_minimum_required(VERSION 3.20)
project(contactrod VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Shape and contact-force estimation for cable-driven continuum robots (quaternion Cosserat model)")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CONTACTROD_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(CONTACTROD_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CONTACTROD_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

add_library(contactrod_warnings INTERFACE)
target_compile_options(contactrod_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(CONTACTROD_WERROR)
  target_compile_options(contactrod_warnings INTERFACE -Werror)
endif()

# Every dependency is a Debian package found through its own CMake config. Nothing is vendored.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)

include(GNUInstallDirs)
include(cmake/ContactrodLibrary.cmake)

# One folder, one responsibility, one target. Dependencies point one way:
#   geometry, model  <-  solver  <-  scenes (file formats)  <-  apps (CLI)
add_subdirectory(geometry)
add_subdirectory(meshes)
add_subdirectory(model)
add_subdirectory(solver)
add_subdirectory(scenes)
add_subdirectory(render)  # off-screen rendering, plots, export: only apps depend on it
add_subdirectory(apps)

if(CONTACTROD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CONTACTROD_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# CMake package so that another project can find_package(contactrod).
include(CMakePackageConfigHelpers)
install(EXPORT contactrodTargets NAMESPACE contactrod:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/contactrod)
configure_package_config_file(cmake/contactrodConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/contactrodConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/contactrod)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/contactrodConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/contactrodConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/contactrodConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/contactrod)
