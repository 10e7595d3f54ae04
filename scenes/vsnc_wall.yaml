# The VSNC robot of vsnc.yaml bending against a flat vessel wall (x = 5 mm) while a sharp corner of the
# vessel (inside the bend) stays out of reach: an example of the `environment` block and of contact along
# a sequence. Both walls may act on the notched part only (region [13 mm, L]). The wall stops the tip:
# its force grows from about 180 mN to 670 mN as the cable tension rises from 3.0 to 4.4 N.
name: vsnc-wall
description: VSNC-like notched NiTi robot pressed against a flat wall, tension 3.0 N to 4.4 N
robot:
  name: vsnc-wall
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
environment:
  - {id: corner, type: point, position: [3.2e-3, 0, 16.2e-3], region: [0.013, 0.02608]}
  - {id: wall, type: plane, point: [5.0e-3, 0, 0], normal: [-1, 0, 0], region: [0.013, 0.02608]}
steps:
  ramp: {from: 3.0, to: 4.4, count: 8, cable: 0}
