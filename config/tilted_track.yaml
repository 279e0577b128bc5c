# A forward camera on a curved track (issue 28): config/tilted.yaml's TurtleBot-class mount
# (optical centre 0.15 m above the floor, 0.1 m ahead of the axle, pitched 40 deg down,
# 640 x 480, 62 deg horizontal field of view: the floor from 0.17 m to 0.63 m ahead of
# base_link) on config/track.yaml's oval (two 3 m straights, two half circles of 1 m
# radius), counter-clockwise at 0.5 m/s. The robot starts 2 cm outside the bottom straight,
# at rest. The detector rectifies the floor with the believed mount and publishes the
# virtual downward camera's features (1 m over base_link, gamma = 1), curvature included
# (curve_features), so the controller runs the curvature feed-forward on a forward camera.
#   ./run.sh experiment --params-file config/tilted_track.yaml
# The first section is read by every node: the camera mount, written once (the
# simulator's camera, the detector's believed mount, the camera of the controller's and
# the visualizer's features). Then each node's own section, owned by that node, written
# /**/<node> so that it applies under any namespace (-r __ns:=/robot1); what it repeats
# overrides the first section (rcl applies sections in the order they first appear).
# The first is /**/* (every node), not /**: rcl puts -p and launch overrides into /**,
# which must come after the node sections to win over them.
/**/*:
  ros__parameters:
    # the camera mount (docs/camera_mount.md)
    camera_height: 0.15
    camera_d: 0.1
    camera_phi: 0.0
    camera_beta: 0.0
    camera_pitch: 0.6981317007977318  # 40 deg down
    camera_roll: 0.0
    virtual_camera_height: 1.0   # the virtual downward camera, gamma = 1

/**/sim_node:
  ros__parameters:
    use_sim_time: false          # the sim owns /clock
    # timing (docs/simulator.md)
    timing_mode: realtime        # realtime | lockstep
    rate_factor: 1.0             # realtime: sim s per wall s
    lockstep_wait_for_features: true
    lockstep_timeout: 1.0        # wall s
    duration: 0.0                # sim s; 0 = forever
    control_period: 0.01         # T_control [s]
    odom_period: 0.02            # T_s [s]
    image_period: 0.1            # T_im [s]
    physics_dt: 0.001            # pymunk step [s]
    # robot (paper, section 4)
    mass: 10.0                   # m [kg]
    inertia: 1.0                 # I [kg m^2]
    half_track: 0.5              # l [m]
    wheel_radius: 0.25           # r [m]
    torque_limit: 20.0           # [N m] per wheel
    torque_timeout: 0.2          # sim s without torques -> zero torque
    lateral_force_limit: 0.0     # [N] side friction; 0 = ideal no-slip
    odom_wheel_speed_noise: 0.0  # [rad/s] std per wheel
    seed: 0
    # scenario: the oval (the line's parameters are unused with path_type waypoints)
    line_a: 1.0
    line_b: 0.0
    line_direction: 1
    path_type: waypoints         # line | arc | waypoints
    path_circle_center: [0.0, 0.0]
    path_circle_radius: 1.0
    path_arc_start: 0.0
    path_arc_angle: 6.283185307179586
    path_waypoints: [-2.5, -1.0, 2.5, -1.0, 2.5, 1.0, -2.5, 1.0]
    path_fillet_radius: 1.0
    path_closed: true
    start_x: -1.5               # the start of the bottom straight, 2 cm below it
    start_y: -1.02
    start_yaw: 0.0
    start_speed: 0.0
    # camera: 640 x 480, 62 deg HFOV, 0.15 m high, 0.1 m ahead of the axle, 40 deg down
    image_width: 640
    image_height: 480
    fx: 532.5694343521658
    fy: 532.5694343521658
    cx: 319.5
    cy: 239.5
    distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
    encoding: mono8
    # floor: dark 5 cm tape on a lighter textured floor, moderate noise
    tape_width: 0.05
    tape_color_rgb: [40.0, 40.0, 40.0]
    floor_color_rgb: [170.0, 170.0, 170.0]
    sky_color_rgb: [200.0, 200.0, 200.0]  # above the horizon (tilted mounts)
    floor_contrast: 25.0
    texture_scale: 0.05
    tile_size: 0.0
    noise_sigma: 3.0
    blur_sigma: 0.0
    brightness_gradient: 0.0

/**/line_detector:
  ros__parameters:
    use_sim_time: true
    # The believed mount (the first section's: here the true one): the floor is rectified
    # with it and the features are the virtual downward camera's (docs/line_detector.md).
    ground_projection: true
    max_lookahead: 0.0           # [m] ahead of base_link; 0 = all the floor in view
    odometry_memory: 0.5         # [m] of tape seen before kept behind the view (odom): the tape
                                 # under the robot, out of this camera's view
    mount_image_width: 640
    mount_image_height: 480
    # Tape: a prior of 0.05 m (any polarity or colour, decided per frame).
    polarity: auto
    tape_width_m: 0.05
    tape_width_px: 0.0
    color_channel: auto        # colour images: auto, gray (luma), red, green or blue
    min_length_px: 0.0         # 0 = auto: 5 tape widths (40 px here)
    min_confidence: 0.5        # calibrated: the probability that the line is right
    roi_x: 0
    roi_y: 0
    roi_width: 0               # 0 = whole image
    roi_height: 0
    # Direction of travel: first frame within +-90 deg of the camera's forward axis (image up),
    # then continuous with the previous frame.
    forward_direction: 0.0
    continuity_timeout: 1.0
    max_jump_theta: 0.5
    unwrap_theta: false
    publish_debug_image: false
    image_qos_reliability: reliable
    image_qos_depth: 5
    # curvature (docs/curved_paths.md): curve_features with rho, theta and kappa of the tape's
    # tangent at its point nearest the optical axis, from a circle fitted within the window
    curvature_enabled: true
    curvature_window: 0.3        # image-plane units (m at h = 1 m): the tape remembered and seen around base_link

/**/controller:
  ros__parameters:
    use_sim_time: true
    mode: adaptive               # kinematic | kinematic_adaptive | dynamic | adaptive (eq. 14)
    control_period: 0.01         # T_control [s]
    # gains (section 4: K = 1, lambda = 10, theta_a = pi/4, k_delta = 1); write floats (1.0, not 1)
    k_theta: 4.0                 # the forward camera: 0.9-1.1 cm RMS against 1.2-1.4 with 2 (docs/camera_mount.md)
    k_w: 4.0
    k_v: 2.0                     # faster speed loop: the regulated v_d is followed (issue 30)
    lambda_gamma: 10.0
    lambda_q1: 10.0
    lambda_q2: 10.0
    lambda_q3: 10.0
    lambda_q4: 10.0
    theta_a: 0.7853981633974483
    k_delta: 3.0                 # per metre of the virtual camera (gamma = 1), as track.yaml
    v_d: 0.5                     # [m/s]
    profile: constant            # constant | ramp
    accel_limit: 0.5             # ramp slope [m/s^2]
    # nominal model = initial estimates, 50 % off the truth (m 10 kg, I 1 kg m^2, gamma 1 1/m)
    mass: 5.0
    inertia: 0.5
    gamma: 0.5
    half_track: 0.5              # l [m]
    wheel_radius: 0.25           # r [m]
    torque_limit: 20.0           # per wheel [N m]
    estimate_min_ratio: 0.05     # projection bounds relative to the nominal values
    estimate_max_ratio: 20.0
    curvature_feedforward: true  # the path's turn rate fed forward in the law
    # the features are the virtual camera's: at the robot's centre, aligned with the body
    camera_d: 0.0
    camera_phi: 0.0
    camera_beta: 0.0
    yaw_pivot_x: 0.1             # optical centre / virtual_camera_height
    yaw_pivot_y: 0.0
    feature_input: curve         # rho, theta and curvature from curve_features
    feature_timeout: 0.5         # [s] of the node's clock
    odometry_timeout: 0.1
    confidence_threshold: 0.5
    future_stamp_tolerance: 0.05
    odometry_history: 2.0
    rho_limit: 20.0              # larger |rho| is implausible (bad CameraInfo): ignored
    # controlled stop on lost line / stale features / the path's end (docs/controller.md)
    stop_mode: brake             # brake | zero_torque
    stop_decel: 1.0              # [m/s^2]
    stop_gain: 4.0               # [1/s]
    search_turn_rate: 0.0        # [rad/s] 0 = no search
    start_search_turn_rate: 0.5  # [rad/s] no line in the first frames: turn left to find it
                                 # (this view sees the floor 0.17-0.63 m ahead only)
    clock_timeout: 1.0           # wall s without /clock -> zero torque on the wall clock
    odometry_frame: odom
    base_frame: base_link
    # robust adaptation (docs/controller.md, "Robust adaptation"); none = the paper
    adaptation_modification: sigma  # none | sigma | e_modification
    adaptation_sigma: 0.3        # [1/s] leakage towards the nominal values
    adaptation_dead_zone: 0.0    # no adaptation while |(e, z2, z3)| <= this; 0 = off
    # regulated speed (docs/controller.md, "Regulated speed"); false = the paper's constant v_d
    regulate_curvature: true
    regulate_tape_end: true
    regulate_confidence: true
    max_lateral_accel: 0.4       # [m/s^2]
    regulation_decel: 0.5        # [m/s^2] towards a curve, to the tape's end
    regulation_accel: 0.5        # [m/s^2] coming back up
    regulation_jerk: 2.0         # [m/s^3]
    min_regulated_speed: 0.1     # [m/s]
    confidence_full_speed: 0.7   # calibrated per mount: 0.65-0.8 on this mount's clean frames
    end_margin: 0.0              # [m]

/**/recorder:
  ros__parameters:
    use_sim_time: true           # log_time = sim time (the /clock of sim_node)
    bag_dir: ""                  # '' = bags/visionpf_<date>_<time> under the working directory
    overwrite: false             # refuse to write into a folder that already holds a bag
    # topics: the default is every topic of docs/interfaces.md (visionpf_ros.topics.RECORDED),
    # relative names resolved in the recorder's namespace
    all_topics: false            # true: also every other topic in the graph, minus exclude_topics
    exclude_topics: [/rosout, /parameter_events]
    discovery_period: 1.0        # wall s between graph polls
    compression: zstd            # MCAP chunk compression: zstd | lz4 | none
    chunk_size: 1048576          # uncompressed bytes per chunk
    flush_period: 1.0            # wall s; SIGKILL loses at most this much (one open chunk)
    qos_depth: 1000              # subscription KEEP_LAST depth
    run_metadata_yaml: ""        # parameter YAML text or file stored in the bag's metadata
    seed: -1                     # -1 = unknown
    fsync: false                 # fsync every chunk (power-loss safety, slower)

/**/visualizer:
  ros__parameters:
    use_sim_time: true           # markers stamped and paced in sim time
    # the features' camera: the virtual downward camera (the lines are drawn at rho h_v)
    camera_height: 1.0
    camera_d: 0.0
