# Test data (tests/test_cli_estimate.cpp, CliEstimate.TheJointSigmasDoNotDependOnTheHeap): written by
# build/bench/accuracy_benchmark --seeds 8 -o DIR exp1 (session 26) as DIR/exp1/seed6/estimate.yaml. Its joint
# sigmas read other last digits with the allocator tuned otherwise before the blocks shared one buffer.
# Estimation scene written by contactrod synth from scenes/exp1_point_loads.yaml
# truth: friction 0.050000, stiffness_scale 0.900000; tip noise sigma 0.0001 m per axis, seed 6
# the steps' point loads are left to the free loads of the estimation block
name: exp1-point-loads
description: "Experiment 1: one, two and three known hanging point loads (10-25 g through pulleys, pulling along -x) on the VSNC robot bent by 2.6 N, no environment.\n"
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
steps:
  - label: 0 no load
    tension: [2.6000000000000001]
    point_loads:
      []
    tip: [0.0047638234343167643, 0.00014764704141323492, 0.02211381832906268]
  - label: 1 load 1 (20 g, C)
    tension: [2.6000000000000001]
    point_loads:
      []
    tip: [0.0039025142917235864, -0.0001291608024932885, 0.022692334175178255]
  - label: 2 load 2 (25 g, B)
    tension: [2.6000000000000001]
    point_loads:
      []
    tip: [0.0044161063783483331, 0.00017147201074624782, 0.022476735388362222]
  - label: 3 loads 3+4 (10 g, A; 15 g, C)
    tension: [2.6000000000000001]
    point_loads:
      []
    tip: [0.0039468097405818362, -0.00016047586100791987, 0.022639371413695507]
  - label: 4 loads 5+6+7 (10 g each, A, B, C)
    tension: [2.6000000000000001]
    point_loads:
      []
    tip: [0.0040893410033573715, 9.3616366004919236e-05, 0.022821449903274092]
estimation:
  tip_sigma: 0.0001
  tension_sigma: 0.05
  friction: {prior: 0.15, sigma: 0.1, min: 0.0, max: 0.6}
  stiffness_scale: {prior: 1.0, sigma: 0.1, min: 0.5, max: 2.0}
  max_iterations: 200
  free_loads:
    - {id: weight_A, interval: [13.0e-3, 17.36e-3], direction: [-1, 0, 0], magnitude_sigma: 0.3, steps: [3, 4]}
    - {id: weight_B, interval: [17.36e-3, 21.72e-3], direction: [-1, 0, 0], magnitude_sigma: 0.3, steps: [2, 4]}
    - {id: weight_C, interval: [21.72e-3, 26.08e-3], direction: [-1, 0, 0], magnitude_sigma: 0.3, steps: [1, 3, 4]}
