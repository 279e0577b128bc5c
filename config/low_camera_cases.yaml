# Cases of `experiment --params-file config/low_camera.yaml` (docs/camera_mount.md, "A low,
# steep camera"): the 0.10 m / 55 deg camera with a 19 mm tape, on the oval of the parameter
# file and on the paper's line y = x. Each case overrides sections of the parameter file; the
# experiment adds lockstep timing, the duration, the seed and the recorder's output.
# True robot: m = 10 kg, I = 1 kg m^2, the virtual camera 1 m high (gamma = 1 1/m).
# The experiment's default duration for these cases (--duration overrides it): at 0.5 m/s one
# lap of the oval from the start (the line needs 20 s).
duration: 45.0
cases:
  adaptive_ff:
    label: oval, adaptive, curvature feed-forward, estimates 50% off
    overrides:
      controller: {mode: adaptive, mass: 5.0, inertia: 0.5, gamma: 0.5,
                   curvature_feedforward: true}
  exact:
    label: oval, dynamic, feed-forward, exact parameters
    overrides:
      controller: {mode: dynamic, mass: 10.0, inertia: 1.0, gamma: 1.0,
                   curvature_feedforward: true}
  line:
    label: the paper's line y = x from 2 cm right of it, adaptive, estimates 50% off
    overrides:
      sim_node: {path_type: line, start_x: 0.01414213562373095, start_y: -0.01414213562373095,
                 start_yaw: 0.7853981633974483}
      controller: {mode: adaptive, mass: 5.0, inertia: 0.5, gamma: 0.5,
                   curvature_feedforward: true}
