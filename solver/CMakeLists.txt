# contactrod::solver - numerical machinery: shooting integration and Newton/continuation on the model.
contactrod_add_library(NAME contactrod_solver EXPORT_NAME solver
  SOURCES src/shooting.cpp src/forward_solver.cpp src/contact.cpp src/contact_solver.cpp src/linear_complementarity.cpp
          src/navigation_solver.cpp src/sensitivity.cpp src/uncertain_parameters.cpp
          src/tip_measurement.cpp src/estimator.cpp src/estimator_sequence.cpp
  PUBLIC_DEPS contactrod_model contactrod_geometry)
