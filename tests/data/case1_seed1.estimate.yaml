# Test data (tests/test_cli_estimate.cpp, CliEstimate.TheJointMinimaAreReportedApartOnlyWhenTheDataCanTellThem):
# the estimation scene build/bench/accuracy_benchmark --seeds 20 wrote for case1, seed 1 (session 27):
# Its joint problem's two starts end within a hundredth of a sigma of each other.
# truth: friction 0.050000, stiffness_scale 0.900000; tip noise sigma 0.0001 m per axis, seed 1
name: case1-point-plane
description: "Case I: the VSNC robot bends from branch 1 into branch 2 of vessel A around a sharp corner (point) and against the far wall of branch 2 (plane); tension 3.8 to 4.2 N, then insertion 0.15 to 0.5 mm.\n"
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
  - {id: corner, type: point, position: [2.32e-3, 0, 19.0e-3], solid_axis: [0.173648, 0, -0.984808], solid_half_angle: 0.174533, region: [0.013, 0.02608]}
  - {id: wall, type: plane, point: [6.40e-3, 0, 0], normal: [-1, 0, 0], region: [0.013, 0.02608]}
solver:
  contact_spacing: 0.08e-3
steps:
  - label: 1 pull 3.8 N
    tension: [3.7999999999999998]
    tip: [0.0051661955779619111, -3.9399956754155307e-06, 0.019153626900961181]
  - label: 2 pull 4.0 N
    tension: [4]
    tip: [0.0050794617985610892, -7.9514624370949214e-05, 0.018856464803469898]
  - label: 3 pull 4.2 N
    tension: [4.2000000000000002]
    tip: [0.0052806924498565921, 0.00010009524310159029, 0.018843726358643689]
  - label: 4 insert 0.15 mm
    tension: [4.2000000000000002]
    insertion: 0.00014999999999999999
    tip: [0.0049984596661934184, -6.4828774147696153e-05, 0.01873495186010948]
  - label: 5 insert 0.25 mm
    tension: [4.2000000000000002]
    insertion: 0.00025000000000000001
    tip: [0.0049451360722783857, -4.9537760760888283e-05, 0.01867968953863575]
  - label: 6 insert 0.35 mm
    tension: [4.2000000000000002]
    insertion: 0.00035
    tip: [0.0050807212242996334, -0.0001744620561668624, 0.018534667187877173]
  - label: 7 insert 0.5 mm
    tension: [4.2000000000000002]
    insertion: 0.00050000000000000001
    tip: [0.0052618336695911695, -8.4545832544076334e-05, 0.018248478820758619]
estimation:
  tip_sigma: 0.0001
  tension_sigma: 0.05
  friction: {prior: 0.15, sigma: 0.1, min: 0.0, max: 0.6}
  stiffness_scale: {prior: 1.0, sigma: 0.1, min: 0.5, max: 2.0}
  max_iterations: 200
