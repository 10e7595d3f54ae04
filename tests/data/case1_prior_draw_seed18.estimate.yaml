# Test data (tests/test_estimation.cpp, EstimationSequence.AJointStepWhoseSequentialEstimateWasInconsistentStartsFromTheContactFreeShape):
# written by build/bench/accuracy_benchmark --seeds 20 --truth-from-priors (session 20), case 1, seed 18; its
# last step's sequential estimate is inconsistent (docs/estimation.md, "Are the reported σ honest?").
# Estimation scene written by contactrod synth from scenes/case1_point_plane.yaml
# truth: friction 0.175696, stiffness_scale 0.996902; tip noise sigma 0.0001 m per axis, tension noise sigma 0.050000 N, seed 18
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
    tension: [3.8034845005798896]
    branch: loading
    tip: [0.0055973797795139286, -5.8192325606110421e-05, 0.020657138667290523]
  - label: 2 pull 4.0 N
    tension: [4.0339854800230537]
    branch: loading
    tip: [0.0053554086456214138, 5.9393467313363528e-06, 0.020555800488059661]
  - label: 3 pull 4.2 N
    tension: [4.215489718910101]
    branch: loading
    tip: [0.0054226278356758091, 6.1144582890561476e-06, 0.019914842479224693]
  - label: 4 insert 0.15 mm
    tension: [4.1885960836065568]
    insertion: 0.00014999999999999999
    branch: loading
    tip: [0.005373009663595241, -6.0977109482513769e-05, 0.019629920148017045]
  - label: 5 insert 0.25 mm
    tension: [4.1230302709186297]
    insertion: 0.00025000000000000001
    branch: loading
    tip: [0.0057633841685258078, -5.2878844648763893e-05, 0.019638589111454725]
  - label: 6 insert 0.35 mm
    tension: [4.1553709654098796]
    insertion: 0.00035
    branch: loading
    tip: [0.0055618015486259024, 6.8389176384147128e-05, 0.019476193909312781]
  - label: 7 insert 0.5 mm
    tension: [4.117582706923435]
    insertion: 0.00050000000000000001
    branch: loading
    tip: [0.0054412870971513004, -0.00011293889993004965, 0.019126275524168183]
estimation:
  tip_sigma: 0.0001
  tension_sigma: 0.050000000000000003
  friction: {prior: 0.15, sigma: 0.1, min: 0.0, max: 0.6}
  stiffness_scale: {prior: 1.0, sigma: 0.1, min: 0.5, max: 2.0}
  max_iterations: 200
