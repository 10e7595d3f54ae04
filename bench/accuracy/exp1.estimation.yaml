# Estimation block of the accuracy benchmark for scenes/exp1_point_loads.yaml (docs/estimation.md): the
# hanging weights are free loads along -x (the pulleys fix their direction) somewhere on the section that
# carries them, magnitude and location unknown, with a weak minimum-force prior (0.3 N); the other
# quantities as in case1.estimation.yaml. Steps 3 and 4 carry two and three weights: from the tip alone
# they are ill-posed, and reported so.
tip_sigma: 1.0e-4
tension_sigma: 0.05
friction: {prior: 0.15, sigma: 0.1, min: 0.0, max: 0.6}
stiffness_scale: {prior: 1.0, sigma: 0.1, min: 0.5, max: 2.0}
max_iterations: 200  # the joint problem crawls along the weakly determined load directions
free_loads:
  - {id: weight_A, interval: [13.0e-3, 17.36e-3], direction: [-1, 0, 0], magnitude_sigma: 0.3, steps: [3, 4]}
  - {id: weight_B, interval: [17.36e-3, 21.72e-3], direction: [-1, 0, 0], magnitude_sigma: 0.3, steps: [2, 4]}
  - {id: weight_C, interval: [21.72e-3, 26.08e-3], direction: [-1, 0, 0], magnitude_sigma: 0.3, steps: [1, 3, 4]}
