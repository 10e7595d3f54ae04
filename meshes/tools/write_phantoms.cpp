// Writes the phantoms of phantoms.hpp as binary STL (mm) into the folder given (default: meshes/data of the
// source tree): phantom_vessel_a.stl (sharp inner corner + flat wall), phantom_vessel_b.stl (curved wall + flat
// wall), phantom_case1.stl and phantom_case2.stl (the vessels of scenes/case1_point_plane.yaml and case2_curved_plane.yaml). tests/test_meshes.cpp checks that the committed files equal what this writes.
#include <cstdio>
#include <exception>
#include <string>

#include "contactrod/meshes/phantoms.hpp"

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : std::string(CONTACTROD_SOURCE_DIR) + "/meshes/data";
  try {
    contactrod::writeStl(contactrod::vesselA(), dir + "/phantom_vessel_a.stl");
    contactrod::writeStl(contactrod::vesselB(), dir + "/phantom_vessel_b.stl");
    contactrod::writeStl(contactrod::case1Vessel(), dir + "/phantom_case1.stl");
    contactrod::writeStl(contactrod::case2Vessel(), dir + "/phantom_case2.stl");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_phantoms: %s\n", e.what());
    return 1;
  }
  std::printf("wrote the phantoms into %s\n", dir.c_str());
  return 0;
}
