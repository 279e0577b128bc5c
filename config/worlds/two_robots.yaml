# Two robots on config/worlds/oval.yaml's oval, half a lap apart.
name: two_robots
params_file: ../track.yaml
floor:
  type: uniform
tapes:
  - name: oval
    type: waypoints
    points: [[-2.5, -1.0], [2.5, -1.0], [2.5, 1.0], [-2.5, 1.0]]
    radius: 1.0
    closed: true
    width: 0.05
    colour: [40, 40, 40]
robots:
  - {name: robot1, x: -1.5, y: -1.25, yaw: 0.0}
  - {name: robot2, x: 1.5, y: 1.25, yaw: 180.0}
