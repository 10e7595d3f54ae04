// Writes the phantoms of phantoms.hpp as binary STL (mm) into the folder given (default: meshes/data of the
// source tree): phantom_vessel_a.stl (sharp inner corner + flat wall) and phantom_vessel_b.stl (curved wall + flat
// wall). tests/test_meshes.cpp checks that the committed files equal what this writes.
#include <cstdio>
#include <exception>
#include <string>

#include "contactrod/meshes/phantoms.hpp"

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : std::string(CONTACTROD_SOURCE_DIR) + "/meshes/data";
  try {
    contactrod::writeStl(contactrod::vesselA(), dir + "/phantom_vessel_a.stl");
    contactrod::writeStl(contactrod::vesselB(), dir + "/phantom_vessel_b.stl");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_phantoms: %s\n", e.what());
    return 1;
  }
  std::printf("wrote %s/phantom_vessel_a.stl and %s/phantom_vessel_b.stl\n", dir.c_str(), dir.c_str());
  return 0;
}
