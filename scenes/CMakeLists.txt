# contactrod::scenes - the scene and result file formats (YAML in, JSON/CSV out). The scene files
# themselves (*.yaml) live beside this file.
contactrod_add_library(NAME contactrod_scenes EXPORT_NAME scenes
  SOURCES src/scene_loader.cpp src/load_cases.cpp src/result_io.cpp src/result_compare.cpp src/measurement.cpp src/synthetic.cpp
  PUBLIC_DEPS contactrod_solver contactrod_geometry
  PRIVATE_DEPS contactrod_meshes yaml-cpp nlohmann_json::nlohmann_json)
