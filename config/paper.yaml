# The paper's scenario (Lapierre, Soetanto & Pascoal, ECC 2003, section 4), for every node.
# What the paper leaves open is fixed here and documented in docs/conventions.md:
# start (0, -2) m, yaw 0, at rest; v_d = 0.5 m/s; theta_a = pi/4; k_delta = 1;
# camera 1 m above the floor (gamma = 1) with a 126.9 deg x 112.6 deg field of view
# (640 x 480, fx = fy = 160 px), so every line closer than 1.5 m is in view.
# Each section is owned by its node; edit only your node's section.
sim_node:
  ros__parameters:
    use_sim_time: false

line_detector:
  ros__parameters:
    use_sim_time: true

controller:
  ros__parameters:
    use_sim_time: true

recorder:
  ros__parameters:
    use_sim_time: true
