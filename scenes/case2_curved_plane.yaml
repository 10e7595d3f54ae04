# Case II of the paper's simulation study (docs/scenes.md): as Case I, but vessel B's septum between
# branch 3 and branch 4 ends in a rounded tip, a CURVED SURFACE, instead of a sharp corner, and the far
# wall of branch 4 is a PLANE. The VSNC robot of vsnc.yaml navigates from branch 3 into branch 4.
# The vessel (world frame = base frame, robot along +z, bending toward +x; SI units):
#   - the septum tip is a fitted quadric, an elliptic cylinder along y seen from outside:
#     F(x) = ((x - x0)/a)^2 + ((z - z0)/b)^2 - 1 with origin x0 = (3.0, 0, 17.6) mm, a = 1.0 mm across,
#     b = 1.5 mm along the vessel, the free side F > 0 (free_side: 1); its left face (x = 2.0 mm) is the
#     right wall of branch 3, its top is at z = 19.1 mm, its right face at x = 4.0 mm;
#   - the far wall of branch 4 is the plane x = 6.62 mm (normal -x), 2.6 mm across from the septum.
#   Both walls act on the notched segment only (region [13 mm, L]); candidate nodes every 0.08 mm as in
#   case 1 (the rounded tip is small: radius of curvature a^2/b = 0.67 mm at its top).
# Steps (loading branch):
#   1-3  the cable is pulled to 3.8, 4.0, 4.2 N: the notched segment sweeps onto the rounded septum tip,
#        whose force rises to 0.22 N, lower than at case 1's sharp corner (0.29 N) at the same tension;
#   4-7  at 4.2 N the robot is inserted by 0.15, 0.3, 0.45, 0.6 mm: the tip meets the far wall of branch
#        4 (from step 5), the septum force falls while the wall force rises; final bend ~153 degrees.
# Resulting forces per step: docs/scenes.md.
name: case2-curved-plane
description: >
  Case II: the VSNC robot bends from branch 3 into branch 4 of vessel B over a rounded septum tip (a
  fitted quadric surface) and against the far wall of branch 4 (plane); tension 3.8 to 4.2 N, then
  insertion 0.15 to 0.6 mm.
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
environment:
  - id: septum
    type: quadric
    origin: [3.0e-3, 0, 17.6e-3]
    A: [[1.0e6, 0, 0], [0, 0, 0], [0, 0, 0.444444444444e6]]   # diag(1/a^2, 0, 1/b^2), 1/m^2
    c: -1
    free_side: 1
    region: [0.013, 0.02608]
  - {id: wall, type: plane, point: [6.62e-3, 0, 0], normal: [-1, 0, 0], region: [0.013, 0.02608]}
solver:
  contact_spacing: 0.08e-3
steps:
  - {label: "1 pull 3.8 N", tension: 3.8}
  - {label: "2 pull 4.0 N", tension: 4.0}
  - {label: "3 pull 4.2 N", tension: 4.2}
  - {label: "4 insert 0.15 mm", tension: 4.2, insertion: 0.15e-3}
  - {label: "5 insert 0.3 mm", tension: 4.2, insertion: 0.3e-3}
  - {label: "6 insert 0.45 mm", tension: 4.2, insertion: 0.45e-3}
  - {label: "7 insert 0.6 mm", tension: 4.2, insertion: 0.6e-3}
