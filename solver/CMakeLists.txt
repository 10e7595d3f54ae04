# contactrod::solver - numerical machinery: shooting integration and Newton/continuation on the model.
contactrod_add_library(NAME contactrod_solver EXPORT_NAME solver
  SOURCES src/shooting.cpp src/forward_solver.cpp src/contact.cpp src/contact_solver.cpp src/differentiation.cpp
          src/linear_complementarity.cpp
          src/navigation_solver.cpp src/sensitivity.cpp src/uncertain_parameters.cpp
          src/tip_measurement.cpp src/estimator.cpp src/estimator_sequence.cpp
  PUBLIC_DEPS contactrod_model contactrod_geometry)

# The shooting pass runs on ceres::Jet scalars, whose derivative part is an Eigen vector of 2 to 18
# doubles. Inside the large pass functions GCC's default inlining limits left Eigen's loops over those
# slots (each Jet sum, product and copy) as out-of-line calls. Wider limits inline them: the same results to
# the last bit, a warm vsnc_wall contact solve 33 % fewer instructions and the estimation step about half
# the time (docs/model.md §8, session 10). Only the inlining heuristics change, not the arithmetic.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(contactrod_solver PRIVATE --param=large-function-growth=800
                         --param=inline-unit-growth=400 --param=max-inline-insns-single=400)
endif()
