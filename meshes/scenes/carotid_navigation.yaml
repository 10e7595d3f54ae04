# Navigation inside a real carotid bifurcation (meshes/data/carotid_bifurcation_sphinxsys.stl, GPL-3.0, see
# meshes/README.md): the vsnc robot of scenes/vsnc.yaml sits on the axis of the common carotid (the cylinder
# `contactrod constraints` fits there: r = 3.05 mm), 2.85 mm above the inlet cap, and its cable is ramped; the
# bending tip meets the wall of the carotid. The wall is the raw mesh (type mesh, mm); the file's flat caps are
# walls of the mesh too. World frame = the mesh frame in metres.
# Measured (contactrod simulate, 14 steps of 0.3 N): no contact up to 1.1 N; from 1.4 N the tip presses on the
# wall: 0.039, 0.100, 0.163, 0.232, 0.329, 0.450, 0.583, 0.679, 0.739, 0.798 and 0.860 N at 4.4 N, every node in
# the lumen (smallest
# gap to the facets >= -1e-12 m). The wall's gap is smoothed across the facet edges (smooth_normals, the default;
# docs/meshes.md); with smooth_normals: false the contact solve fails from 3.5 N on (a stalled line search, or the
# iteration limit).
name: carotid-navigation
description: the vsnc robot in the common carotid of a real carotid bifurcation (raw mesh), cable ramped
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
  position: [1.766034e-03, 5.909120e-03, -2.900000e-02]
  quaternion_wxyz: [0.997902982, 0.050316390, 0.040717316, -0.000000000]
environment:
  - {id: carotid, type: mesh, file: ../data/carotid_bifurcation_sphinxsys.stl, scale: 1.0e-3}
steps:
  ramp: {from: 0.5, to: 4.4, count: 14, cable: 0}
