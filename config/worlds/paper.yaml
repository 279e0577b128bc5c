# The paper's world (Lapierre et al. 2003, section 4), the simulator's default: the straight
# tape y = x on today's uniform grey floor, the robot at (0, -2) heading along +x.
# Renders bit-identically to the simulator without a world file (docs/worlds.md).
#   ./run.sh experiment --world config/worlds/paper.yaml
name: paper
floor:
  type: uniform
  colour: [170, 170, 170]
  contrast: 25.0
  texture_scale: 0.05
  tile_size: 0.0
tapes:
  - name: line
    type: line            # the infinite line y = a x + b
    a: 1.0
    b: 0.0
    direction: 1          # travelled towards increasing x
    width: 0.05
    colour: [40, 40, 40]
camera_effects:
  noise_sigma: 3.0
  blur_sigma: 0.0
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
robots:
  - {name: robot1, x: 0.0, y: -2.0, yaw: 0.0}
