# config/track.yaml's oval as a world: two 3 m straights and two half circles of 1 m radius,
# travelled counter-clockwise; the robot starts 0.25 m outside the bottom straight.
#   ./run.sh experiment --world config/worlds/oval.yaml
name: oval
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
