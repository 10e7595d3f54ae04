# Off-screen rendering of results (OSMesa, llvmpipe), plots and 3-D export (assimp): docs/rendering.md.
# Only the apps depend on this library. Private: contactrod_meshes (the vessel wall meshes a result names),
# contactrod_scenes (its atomic file writer).
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)  # link only libOSMesa, never libGL as well
find_package(PNG REQUIRED)
find_package(assimp REQUIRED)
contactrod_add_library(NAME contactrod_render EXPORT_NAME render
  SOURCES src/result_document.cpp src/geometry_builder.cpp src/renderer.cpp src/image.cpp src/font.cpp
          src/plot.cpp src/export.cpp src/render_run.cpp
  PUBLIC_DEPS contactrod_geometry Eigen3::Eigen
  PRIVATE_DEPS contactrod_scenes contactrod_meshes PkgConfig::OSMESA PNG::PNG assimp::assimp nlohmann_json::nlohmann_json)
