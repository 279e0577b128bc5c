# The paper's scenario (Lapierre, Soetanto & Pascoal, ECC 2003, section 4), for every node.
# What the paper leaves open is fixed here and documented in docs/conventions.md:
# start (0, -2) m, yaw 0, at rest; v_d = 0.5 m/s; theta_a = pi/4; k_delta = 1;
# camera 1 m above the floor (gamma = 1) with a 126.9 deg x 112.6 deg field of view
# (640 x 480, fx = fy = 160 px), so every line closer than 1.5 m is in view.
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
    camera_height: 1.0
    camera_d: 0.0
    camera_phi: 0.0
    camera_beta: 0.0
    camera_pitch: 1.5707963267948966  # pi/2: straight down (docs/camera_mount.md)
    camera_roll: 0.0
    virtual_camera_height: 1.0   # ground truth of tilted mounts only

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
    # scenario: the line y = x travelled towards +x, start (0, -2), yaw 0, at rest
    world_file: ""               # a world file (docs/worlds.md) overrides the tape, floor and start
    floor_type: ""               # '' = the world's floor; uniform | wood | tiles | carpet | ...
    line_a: 1.0
    line_b: 0.0
    line_direction: 1
    path_type: line              # line | arc | waypoints (curved tracks: config/track.yaml)
    path_circle_center: [0.0, 0.0]
    path_circle_radius: 1.0
    path_arc_start: 0.0
    path_arc_angle: 6.283185307179586
    path_waypoints: [-2.5, -1.0, 2.5, -1.0, 2.5, 1.0, -2.5, 1.0]
    path_fillet_radius: 1.0
    path_closed: true
    start_x: 0.0
    start_y: -2.0
    start_yaw: 0.0
    start_speed: 0.0
    # camera: 640 x 480, fx = fy = 160 px, 1 m above the floor (gamma = 1), centred
    image_width: 640
    image_height: 480
    fx: 160.0
    fy: 160.0
    cx: 319.5
    cy: 239.5
    distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
    encoding: mono8
    image_transport: raw  # or compressed: CompressedImage on camera/image_raw/compressed
    compressed_format: png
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
    # Tape: about 0.05 m wide (any polarity or colour, decided per frame), camera about 1 m
    # above the floor: priors that order the search, never gates (the width is measured).
    polarity: auto
    tape_width_m: 0.05
    tape_width_px: 0.0
    color_channel: auto        # colour images: auto, gray (luma), red, green or blue
    min_length_px: 0.0         # 0 = no minimum beyond the tape finder's own
    min_confidence: 0.5        # calibrated: the probability that the line is right
    roi_x: 0
    roi_y: 0
    roi_width: 0               # 0 = whole image
    roi_height: 0
    # Direction of travel: first frame within +-90 deg of the camera's forward axis (image up),
    # then continuous with the previous frame.
    forward_direction: 0.0
    continuity_timeout: 1.0
    max_jump_theta: 0.5        # a direction jump larger than this is no line
    unwrap_theta: false
    publish_debug_image: false
    image_qos_reliability: reliable
    image_qos_depth: 5
    image_transport: raw  # compressed: take camera/image_raw/compressed (as the sim's)

/**/controller:
  ros__parameters:
    use_sim_time: true
    mode: adaptive               # kinematic | kinematic_adaptive | dynamic | adaptive (eq. 14)
    control_period: 0.01         # T_control [s]
    # gains (section 4: K = 1, lambda = 10, theta_a = pi/4, k_delta = 1); write floats (1.0, not 1)
    k_theta: 1.0
    k_w: 1.0
    k_v: 1.0
    lambda_gamma: 10.0
    lambda_q1: 10.0
    lambda_q2: 10.0
    lambda_q3: 10.0
    lambda_q4: 10.0
    theta_a: 0.7853981633974483
    k_delta: 1.0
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
    curvature_feedforward: true  # no effect on a straight line (curvature 0)
    feature_input: line          # line_features (straight-line fit); curve: curve_features
    # on-line estimate of the camera's yaw error (docs/camera_mount.md); false = the paper
    yaw_estimate: false
    lambda_beta: 0.5
    yaw_bound: 0.35              # [rad]
    yaw_pivot_x: 0.0             # optical centre / virtual_camera_height
    yaw_pivot_y: 0.0
    feature_timeout: 0.5         # [s] of the node's clock
    odometry_timeout: 0.1
    confidence_threshold: 0.5
    future_stamp_tolerance: 0.05
    odometry_history: 2.0
    rho_limit: 20.0              # larger |rho| is implausible (bad CameraInfo): ignored
    # controlled stop on lost line / stale features (docs/controller.md, "Reliability")
    stop_mode: brake             # brake | zero_torque
    stop_decel: 1.0              # [m/s^2]
    stop_gain: 4.0               # [1/s]
    search_turn_rate: 0.0        # [rad/s] 0 = no search
    start_search_turn_rate: 0.0  # [rad/s] 0 = no search at the start
    clock_timeout: 1.0           # wall s without /clock -> zero torque on the wall clock
    odometry_frame: odom
    base_frame: base_link
    # robust adaptation (docs/controller.md, "Robust adaptation"); none = the paper
    adaptation_modification: none  # none | sigma | e_modification
    adaptation_sigma: 0.3        # [1/s] leakage (used with sigma, e_modification)
    adaptation_dead_zone: 0.0    # no adaptation while |(e, z2, z3)| <= this; 0 = off
    # regulated speed (docs/controller.md, "Regulated speed"); false = the paper's constant v_d
    regulate_curvature: false
    regulate_tape_end: false
    regulate_confidence: false
    max_lateral_accel: 0.4       # [m/s^2]
    regulation_decel: 0.5        # [m/s^2] towards a curve, to the tape's end
    regulation_accel: 0.5        # [m/s^2] coming back up
    regulation_jerk: 2.0         # [m/s^3]
    min_regulated_speed: 0.1     # [m/s]
    confidence_full_speed: 0.9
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
    image_format: png            # images stored as T/compressed (png | jpeg), or raw as they came
    jpeg_quality: 80             # of image_format jpeg

/**/visualizer:
  ros__parameters:
    use_sim_time: true           # markers stamped and paced in sim time
    footprint_length: 0.8        # [m] drawn outline; width 2 l = 1 m
    footprint_width: 1.0
    publish_period: 0.1          # [s] of sim time
