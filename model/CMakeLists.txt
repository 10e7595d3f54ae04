# contactrod::model - the physics only: cross-sections, materials, cable friction, the discretised robot.
# It knows nothing of solvers, file formats or geometry libraries.
contactrod_add_library(NAME contactrod_model EXPORT_NAME model
  SOURCES src/cross_section.cpp src/material.cpp src/robot.cpp
  PUBLIC_DEPS Eigen3::Eigen Ceres::ceres)
