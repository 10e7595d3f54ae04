# Test data (tests/test_cli_estimate.cpp, CliEstimate.TheJointMinimaAreReportedApartOnlyWhenTheDataCanTellThem):
# the estimation scene build/bench/accuracy_benchmark --seeds 20 wrote for case2, seed 4 (session 27):
# Its joint problem's two starts end at two minima, friction 0.045 and 0.179 (chi^2/2 9.36 and 38.0).
# truth: friction 0.050000, stiffness_scale 0.900000; tip noise sigma 0.0001 m per axis, seed 4
name: case2-curved-plane
description: "Case II: the VSNC robot bends from branch 3 into branch 4 of vessel B over a rounded septum tip (a fitted quadric surface) and against the far wall of branch 4 (plane); tension 3.8 to 4.2 N, then insertion 0.15 to 0.6 mm.\n"
robot:
  name: vsnc
  material:
    type: superelastic
    poisson_ratio: 0.33
    loading: [[0, 0], [0.0125, 500.0e6], [0.06, 580.0e6], [0.09, 900.0e6]]
    unloading: [[0, 0], [0.005, 200.0e6], [0.055, 250.0e6], [0.09, 900.0e6]]
  sections:
    - name: transition
      type: tube
      length: 13.0e-3
      outer_diameter: 1.8e-3
      inner_diameter: 1.4e-3
    - name: A
      type: notched
      outer_diameter: 1.8e-3
      inner_diameter: 1.4e-3
      notch: {count: 4, depth: 1.50e-3, height: 0.6e-3, spacing: 0.49e-3}
    - name: B
      type: notched
      outer_diameter: 1.8e-3
      inner_diameter: 1.4e-3
      notch: {count: 4, depth: 1.55e-3, height: 0.6e-3, spacing: 0.49e-3}
    - name: C
      type: notched
      outer_diameter: 1.8e-3
      inner_diameter: 1.4e-3
      notch: {count: 4, depth: 1.60e-3, height: 0.6e-3, spacing: 0.49e-3}
  cables:
    - name: pull
      offset: [0.7e-3, 0.0]
      anchor: tip
      friction: 0.15
      routing: notch_edges
base:
  position: [0, 0, 0]
  quaternion_wxyz: [1, 0, 0, 0]
environment:
  - id: septum
    type: quadric
    origin: [3.0e-3, 0, 17.6e-3]
    A: [[1.0e6, 0, 0], [0, 0, 0], [0, 0, 0.444444444444e6]]
    c: -1
    free_side: 1
    region: [0.013, 0.02608]
  - {id: wall, type: plane, point: [6.62e-3, 0, 0], normal: [-1, 0, 0], region: [0.013, 0.02608]}
solver:
  contact_spacing: 0.08e-3
steps:
  - label: 1 pull 3.8 N
    tension: [3.7999999999999998]
    tip: [0.0053944886970378574, 0.00014606155098297413, 0.018950416541722928]
  - label: 2 pull 4.0 N
    tension: [4]
    tip: [0.0053081424061892464, -6.7088659181236402e-05, 0.018860939643501738]
  - label: 3 pull 4.2 N
    tension: [4.2000000000000002]
    tip: [0.0052997322288646414, 7.2795078206170581e-05, 0.018723259195526237]
  - label: 4 insert 0.15 mm
    tension: [4.2000000000000002]
    insertion: 0.00014999999999999999
    tip: [0.0054599456728597062, -0.00022643469873498718, 0.018636116155325663]
  - label: 5 insert 0.3 mm
    tension: [4.2000000000000002]
    insertion: 0.00029999999999999997
    tip: [0.0053341139903854261, 5.6807214614288506e-05, 0.018467875879825912]
  - label: 6 insert 0.45 mm
    tension: [4.2000000000000002]
    insertion: 0.00044999999999999999
    tip: [0.0052789697116394328, 2.2556763504881347e-05, 0.018513246346542615]
  - label: 7 insert 0.6 mm
    tension: [4.2000000000000002]
    insertion: 0.00059999999999999995
    tip: [0.0052851248656236235, 9.2213782361164832e-05, 0.018342943988344275]
estimation:
  tip_sigma: 0.0001
  tension_sigma: 0.05
  friction: {prior: 0.15, sigma: 0.1, min: 0.0, max: 0.6}
  stiffness_scale: {prior: 1.0, sigma: 0.1, min: 0.5, max: 2.0}
  max_iterations: 200
