# Cases of `experiment --params-file config/tilted_track.yaml` (docs/curved_paths.md, "Track
# experiment"): the adaptive controller with every estimate 50 % off, with the curvature
# feed-forward and without it (the paper's straight-line law on curves), and the dynamic law
# with exact parameters (with feed-forward). Each case overrides sections of the parameter
# file; the experiment adds lockstep timing, the duration, the seed and the recorder's output.
# True robot: m = 10 kg, I = 1 kg m^2, the virtual camera 1 m high (gamma = 1 1/m).
cases:
  adaptive_ff:
    label: adaptive, curvature feed-forward, estimates 50% off
    overrides:
      controller: {mode: adaptive, mass: 5.0, inertia: 0.5, gamma: 0.5,
                   curvature_feedforward: true}
  adaptive_no_ff:
    label: adaptive, no feed-forward, estimates 50% off
    overrides:
      controller: {mode: adaptive, mass: 5.0, inertia: 0.5, gamma: 0.5,
                   curvature_feedforward: false}
  exact:
    label: dynamic, feed-forward, exact parameters
    overrides:
      controller: {mode: dynamic, mass: 10.0, inertia: 1.0, gamma: 1.0,
                   curvature_feedforward: true}
