# A warehouse aisle loop: concrete floor, 50 mm yellow tape, shadows of racks fixed in the
# world, a gradient of the hall's light and a specular spot under a skylight.
name: warehouse
floor:
  type: concrete
  colour: [150, 148, 140]
  seed: 1
tapes:
  - name: aisle
    type: waypoints
    points: [[-4.0, -2.0], [4.0, -2.0], [4.0, 2.0], [-4.0, 2.0]]
    radius: 1.2
    closed: true
    width: 0.05
    colour: [235, 195, 40]
    wear: 0.15
lighting:
  gradient: [0.04, 0.0]          # 4 % more light per metre towards +x
  shadows:
    - polygon: [[-1.0, -3.0], [0.2, -3.0], [0.2, -1.5], [-1.0, -1.5]]   # a rack's shadow
      darkness: 0.5
      softness: 0.05
    - polygon: [[2.8, 0.5], [5.0, 0.5], [5.0, 1.1], [2.8, 1.1]]
      darkness: 0.35
      softness: 0.15
  spots:
    - {centre: [-3.0, 2.0], radius: 0.25, intensity: 90}
camera_effects:
  noise_sigma: 3.0
  shot_noise: 0.3
robots:
  - {name: robot1, x: -2.0, y: -2.1, yaw: 0.0}
