# An S-curve open at both ends: a 0.6 m left bend and a 1.5 m right bend joined by a
# straight, 1 m lead-in and lead-out. The robot starts on the lead-in, 5 cm right of the tape.
#   ./run.sh experiment --world config/worlds/scurve.yaml
name: scurve
floor:
  type: uniform
tapes:
  - name: s-curve
    type: pieces
    start: [0.0, 0.0, 0.0]     # x [m], y [m], heading [deg]
    pieces:
      - straight: 1.0
      - arc: {radius: 0.6, angle: 90.0}     # left
      - straight: 1.0
      - arc: {radius: 1.5, angle: -90.0}    # right
      - straight: 1.0
    width: 0.05
    colour: [40, 40, 40]
robots:
  - {name: robot1, x: 0.3, y: -0.05, yaw: 0.0}
