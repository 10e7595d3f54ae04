# Experiment 1 of the paper (docs/scenes.md): known point loads, no environment. Weights hang from the
# VSNC robot of vsnc.yaml at known notches; strings over pulleys turn their pull into a fixed world
# direction, -x: in the bending plane, perpendicular to the base axis, against the bend. They are dead
# loads (MODEL.md §3 of the project brief, point loads) at the centreline point p(s). g = 9.81 m/s^2:
#   10 g = 0.0981 N, 15 g = 0.14715 N, 20 g = 0.1962 N, 25 g = 0.24525 N.
# The cable holds 2.6 N (a 74 degree bend in free space, on the superelastic plateau, where the robot is
# most compliant). The steps give the load sets of the paper: none (reference), a single load (1, then 2),
# two loads (3 + 4) and three loads (5 + 6 + 7). Each step is solved from the one before (warm start);
# the shapes and the base reactions are in result.json; tip positions per step: docs/scenes.md.
# Arc lengths: the notched segment starts at s = 13 mm; section A 13-17.36, B 17.36-21.72, C 21.72-26.08.
name: exp1-point-loads
description: >
  Experiment 1: one, two and three known hanging point loads (10-25 g through pulleys, pulling along -x)
  on the VSNC robot bent by 2.6 N, no environment.
robot:
  name: vsnc
  material:
    type: superelastic
    poisson_ratio: 0.33
    loading:   [[0, 0], [0.0125, 500.0e6], [0.06, 580.0e6], [0.09, 900.0e6]]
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
  - {label: "0 no load", tension: 2.6, point_loads: []}
  - label: "1 load 1 (20 g, C)"
    tension: 2.6
    point_loads: [{s: 24.5e-3, force: [-0.1962, 0, 0]}]
  - label: "2 load 2 (25 g, B)"
    tension: 2.6
    point_loads: [{s: 20.0e-3, force: [-0.24525, 0, 0]}]
  - label: "3 loads 3+4 (10 g, A; 15 g, C)"
    tension: 2.6
    point_loads: [{s: 16.0e-3, force: [-0.0981, 0, 0]}, {s: 25.5e-3, force: [-0.14715, 0, 0]}]
  - label: "4 loads 5+6+7 (10 g each, A, B, C)"
    tension: 2.6
    point_loads:
      - {s: 16.5e-3, force: [-0.0981, 0, 0]}
      - {s: 20.5e-3, force: [-0.0981, 0, 0]}
      - {s: 25.0e-3, force: [-0.0981, 0, 0]}
