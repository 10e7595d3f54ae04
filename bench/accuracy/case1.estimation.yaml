# Estimation block of the accuracy benchmark for scenes/case1_point_plane.yaml (docs/estimation.md): the
# nominal friction coefficient 0.15 and stiffness scale 1 as priors, the tension measured within 0.05 N,
# tips measured with 0.1 mm per axis.
tip_sigma: 1.0e-4
tension_sigma: 0.05
friction: {prior: 0.15, sigma: 0.1, min: 0.0, max: 0.6}
stiffness_scale: {prior: 1.0, sigma: 0.1, min: 0.5, max: 2.0}
max_iterations: 200   # the default now; with the earlier default of 50 three joint problems of a 10 %-stiff truth stopped
