# Cases of `experiment` (docs/experiment.md): the paper's section 4 compares the dynamic
# controller with every estimate 50 % off, without and with adaptation, and (as a reference)
# with the exact parameters. Each case overrides sections of the parameter file
# (config/paper.yaml by default); the experiment itself adds lockstep timing, the duration,
# the seed and the recorder's output. Write floats as floats (5.0, not 5).
# True robot: m = 10 kg, I = 1 kg m^2, camera 1 m high (gamma = 1 1/m).
cases:
  nonadaptive:
    label: non-adaptive, estimates 50% off
    overrides:
      controller: {mode: dynamic, mass: 5.0, inertia: 0.5, gamma: 0.5}
  adaptive:
    label: adaptive, initial estimates 50% off
    overrides:
      controller: {mode: adaptive, mass: 5.0, inertia: 0.5, gamma: 0.5}
  exact:
    label: non-adaptive, exact parameters
    overrides:
      controller: {mode: dynamic, mass: 10.0, inertia: 1.0, gamma: 1.0}
