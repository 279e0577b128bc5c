# A TurtleBot3-autorace-like track: a white line on a dark mat, a closed circuit of straights,
# a hairpin, an S-section and a wide curve, drawn as SVG path data (1 unit = 1 cm, y down as
# in SVG). The camera has the effects of a cheap one: motion blur, vignetting, barrel
# distortion (CameraInfo reports it), shot noise.
name: autorace
floor:
  type: uniform
  colour: [45, 45, 48]
  contrast: 6.0
  texture_scale: 0.02
tapes:
  - name: circuit
    type: svg
    scale: 0.01
    d: >-
      M 0 0 L 250 0 A 75 75 0 0 1 250 150 L 200 150
      C 150 150 150 230 100 230 C 50 230 50 150 0 150
      A 75 75 0 0 1 0 0 Z
    width: 0.05
    colour: [235, 235, 230]
camera_effects:
  noise_sigma: 2.0
  shot_noise: 0.4
  motion_blur: 0.01
  vignetting: 0.35
  distortion: [-0.05, 0.01, 0.0, 0.0, 0.0]
robots:
  - {name: robot1, x: 0.5, y: 0.05, yaw: 0.0}
