# A closed loop with 0.4 m bends (a 3 m x 1.5 m rectangle, every corner a 0.4 m fillet entered
# through 0.15 m clothoids), travelled counter-clockwise.
name: tight_loop
floor:
  type: uniform
tapes:
  - name: loop
    type: waypoints
    points: [[-1.5, -0.75], [1.5, -0.75], [1.5, 0.75], [-1.5, 0.75]]
    radius: 0.4
    transition: 0.15
    closed: true
    width: 0.05
    colour: [40, 40, 40]
robots:
  - {name: robot1, x: -0.8, y: -0.8, yaw: 0.0}
