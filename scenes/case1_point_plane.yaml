# Case I of the paper's simulation study (MODEL.md §6 of the project brief, docs/scenes.md): the VSNC robot of vsnc.yaml
# navigates from branch 1 to branch 2 of vessel A past a POINT (a sharp corner) and a PLANE.
# The vessel (world frame = base frame, robot along +z, bending toward +x; SI units):
#   - branch 1 runs along +z around the robot; its right wall ends at z = 19.0 mm in a sharp corner, the
#     tip of the septum between branch 1 and branch 2: point (2.32, 0, 19.0) mm, 1.42 mm to the right of the
#     straight robot's surface (robot radius 0.9 mm);
#     The septum is solid below the corner: a cone of half-angle 10 degrees (0.174533 rad) around an axis
#     10 degrees off -z towards +x, so that its left side is branch 1's wall x = 2.32 mm (point
#     `solid_axis`, `solid_half_angle`). Without it the corner is a bare point, and a robot that has swung
#     through it could rest on it from inside the septum;
#   - branch 2 turns back down on the far side of that septum (a hairpin, as in the carotid siphon); its
#     far wall is the plane x = 6.40 mm (normal -x, into the lumen), 4.1 mm across from the corner.
#   Both walls may act on the notched segment only: region [13 mm, L] (the paper lets the user pick the
#   candidate regions; a fixed region also keeps the candidate nodes, hence the warm start of the contact
#   forces, the same from step to step).
# Candidate nodes every 0.08 mm: the corner is a point, and between two nodes the centreline can come
# closer to it than at the nodes by about h^2 / (8 r); 0.08 mm keeps that below 1 um (the default L/96 =
# 0.27 mm lets it reach ~10 um).
# Steps (the loading branch throughout):
#   1-3  the cable is pulled to 3.8, 4.0, 4.2 N: the bending notches sweep into the corner, which then
#        holds the robot back while the distal notches curl over it (the corner force rises to 0.29 N);
#   4-7  at 4.2 N the robot is inserted by 0.15, 0.25, 0.35, 0.5 mm: its tip meets the far wall of branch
#        2 and slides down it while the bend tightens; the hook lifts off the corner (corner force falls)
#        while the wall force rises to 0.23 N; the final bend is 152 degrees.
# Resulting forces per step: docs/scenes.md.
name: case1-point-plane
description: >
  Case I: the VSNC robot bends from branch 1 into branch 2 of vessel A around a sharp corner (point) and
  against the far wall of branch 2 (plane); tension 3.8 to 4.2 N, then insertion 0.15 to 0.5 mm.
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
  - {id: corner, type: point, position: [2.32e-3, 0, 19.0e-3], solid_axis: [0.173648, 0, -0.984808],
     solid_half_angle: 0.174533, region: [0.013, 0.02608]}
  - {id: wall, type: plane, point: [6.40e-3, 0, 0], normal: [-1, 0, 0], region: [0.013, 0.02608]}
solver:
  contact_spacing: 0.08e-3
steps:
  - {label: "1 pull 3.8 N", tension: 3.8}
  - {label: "2 pull 4.0 N", tension: 4.0}
  - {label: "3 pull 4.2 N", tension: 4.2}
  - {label: "4 insert 0.15 mm", tension: 4.2, insertion: 0.15e-3}
  - {label: "5 insert 0.25 mm", tension: 4.2, insertion: 0.25e-3}
  - {label: "6 insert 0.35 mm", tension: 4.2, insertion: 0.35e-3}
  - {label: "7 insert 0.5 mm", tension: 4.2, insertion: 0.5e-3}
