# contactrod::geometry - the environment: analytic wall constraints (point, plane, sphere, cylinder,
# quadric) and, with the vessel-mesh issue, triangle meshes. Knows nothing of the rod or the solver.
contactrod_add_library(NAME contactrod_geometry EXPORT_NAME geometry
  SOURCES src/constraints.cpp src/wall_constraint.cpp src/point_constraint.cpp src/plane_constraint.cpp
          src/sphere_constraint.cpp src/cylinder_constraint.cpp src/quadric_constraint.cpp
  PUBLIC_DEPS Eigen3::Eigen)
