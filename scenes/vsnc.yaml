# The reference robot of MODEL.md §9 (the specification in the project brief, not in this repository;
# docs/model.md): a VSNC-like cable-driven variable-stiffness notched NiTi tube.
# The paper's exact dimensions are unknown; these are a consistent, documented set:
#   total length 26.08 mm = 13 mm straight transition tube + 3 notched sections A, B, C of 4 notches,
#   OD 1.8 mm, ID 1.4 mm, notch height h = 0.6 mm, uncut spacing c = 0.49 mm (one notch = 1.09 mm),
#   cut depths 1.50 / 1.55 / 1.60 mm (stiff proximal A to soft distal C), so that the spine strain stays
#   inside the superelastic range (peak strain per portion is in result.json).
# Material: the illustrative superelastic NiTi tables of MODEL.md §4 (initial modulus 40 GPa).
# One cable on the cut side (+x) at the inner wall (0.7 mm), anchored at the tip, guided at both edges of
# every notch, continuously routed through the transition tube, friction 0.15.
# Sequence: the proximal tension is ramped from 0.2 N to 4.4 N (loading). Section C closes its notches
# first, then B bends; at 4.4 N the tip is bent past 150 degrees with a peak spine strain below 8 %.
# (Releasing the cable switches to the unloading branch of MODEL.md §4, which restarts the unloading
# table from zero strain: see docs/model.md §4, "Limitation", before reading bends right after a reversal.)
name: vsnc
description: VSNC-like notched NiTi robot, cable tension ramped from 0.2 N to 4.4 N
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
steps:
  ramp: {from: 0.2, to: 4.4, count: 22, cable: 0}
