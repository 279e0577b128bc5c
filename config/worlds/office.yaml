# An office corridor: wood floor, 19 mm black tape with S-bends (a radius per corner), a
# worn stretch and a gap (a doorway), and a branch from a side room that ends on the main
# tape (a T-junction; the branch is a polyline from a CSV file).
name: office
floor:
  type: wood
  colour: [190, 150, 110]
  seed: 3
tapes:
  - name: corridor
    type: waypoints
    points: [[-1.0, 0.0], [3.0, 0.0], [4.5, 1.2], [6.0, 0.0], [7.5, -1.0], [9.5, -1.0]]
    radius: [1.2, 0.8, 0.8, 1.2]    # one per corner (points 1 .. 4)
    width: 0.019
    colour: [25, 25, 25]
    wear: 0.3
    gaps: [[8.9, 9.05]]             # a doorway threshold without tape
  - name: side-room
    type: csv
    file: office_branch.csv
    width: 0.019
    colour: [25, 25, 25]
robots:
  - {name: robot1, x: -0.6, y: -0.03, yaw: 0.0}
