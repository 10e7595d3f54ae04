# contactrod::meshes - vessel wall meshes: import (assimp, a VTP reader on tinyxml2 + zlib), repair and capping
# (CGAL PMP), the mesh wall constraint (a point search over FCL's BVH), candidate contact regions (FCL), constraint
# extraction (CGAL Efficient RANSAC; quadrics by Taubin + a Sampson refinement in Ceres, quadric_fit.cpp only) and
# phantoms. CGAL is compiled in two translation units only (mesh_repair, ransac: about a minute each on 2 cores), FCL
# in one (capsule_chain); their headers never reach a public header.
# None of the CGAL parts used here needs CGAL_Eigen3_support (no jet fitting, region growing or skeletons).
find_package(CGAL REQUIRED)
find_package(octomap REQUIRED)  # fcl's interface links octomap
find_package(fcl REQUIRED)
find_package(assimp REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(ZLIB REQUIRED)

contactrod_add_library(NAME contactrod_meshes EXPORT_NAME meshes
  SOURCES src/triangle_mesh.cpp src/mesh_read.cpp src/ply_off_check.cpp src/vtp_reader.cpp src/mesh_repair.cpp src/mesh_wall.cpp
          src/capsule_chain.cpp src/ransac.cpp src/quadric_fit.cpp src/extraction.cpp src/phantoms.cpp
  PUBLIC_DEPS contactrod_geometry Eigen3::Eigen
  PRIVATE_DEPS CGAL::CGAL Ceres::ceres fcl assimp::assimp tinyxml2::tinyxml2 ZLIB::ZLIB)

# Regenerates meshes/data/phantom_vessel_{a,b}.stl (not installed).
add_executable(write_phantoms tools/write_phantoms.cpp)
target_link_libraries(write_phantoms PRIVATE contactrod_meshes contactrod_warnings)
target_compile_definitions(write_phantoms PRIVATE CONTACTROD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
