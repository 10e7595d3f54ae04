# Test data (tests/test_estimation.cpp, EstimationSequence.AStepOutOfReachOnTheBranchOfTheStepBeforeIsEstimatedAgainFromTheContactFreeShape):
# written by contactrod synth scenes/case2_curved_plane.yaml --true friction=0.05 --true stiffness_scale=0.9
# --tip-noise 5e-4 --seed 3 (session 26). Warm-started along the sequence, steps 1 and 2 (from 0) came out
# inconsistent, 8.7 and 7.7 mm from their tips with 5.4 N on the septum.
# Estimation scene written by contactrod synth from scenes/case2_curved_plane.yaml
# truth: friction 0.050000, stiffness_scale 0.900000; tip noise sigma 0.0005 m per axis, seed 3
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
    tip: [0.004738931234484085, 0.00013118864213438011, 0.01813951495111505]
  - label: 2 pull 4.0 N
    tension: [4]
    tip: [0.0058086310588000116, -0.0010047152595574398, 0.019286839301707968]
  - label: 3 pull 4.2 N
    tension: [4.2000000000000002]
    tip: [0.0049633016763225429, 0.00079262074752112807, 0.018359458494071102]
  - label: 4 insert 0.15 mm
    tension: [4.2000000000000002]
    insertion: 0.00014999999999999999
    tip: [0.0055259111105807604, 0.00010954065951393656, 0.01822163103167419]
  - label: 5 insert 0.3 mm
    tension: [4.2000000000000002]
    insertion: 0.00029999999999999997
    tip: [0.0057240341643449988, 6.8565297870160441e-05, 0.01904143934463504]
  - label: 6 insert 0.45 mm
    tension: [4.2000000000000002]
    insertion: 0.00044999999999999999
    tip: [0.0049971492647412222, -2.8280945608477595e-06, 0.018684806392562502]
  - label: 7 insert 0.6 mm
    tension: [4.2000000000000002]
    insertion: 0.00059999999999999995
    tip: [0.0046930884222927873, -0.00026710975097021377, 0.018060076581705657]
estimation:
  tip_sigma: 0.00050000000000000001
